include!("../blob_input.rs");

fn main() {
    embed_blob("RV32IMAC memory map (4 MiB flash)", 4 * 1024 * 1024);
}
