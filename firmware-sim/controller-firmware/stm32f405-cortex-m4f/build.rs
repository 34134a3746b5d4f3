include!("../blob_input.rs");

fn main() {
    embed_blob("STM32F405", 1024 * 1024);
}
