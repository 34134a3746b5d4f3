include!("../blob_input.rs");

fn main() {
    // The HiFive1 Rev B's 4 MiB of SPI flash, less the 64 KiB its boot loader keeps.
    embed_blob("FE310 (HiFive1 Rev B: 4 MiB flash less 64 KiB for the boot loader)", 4 * 1024 * 1024 - 64 * 1024);
}
