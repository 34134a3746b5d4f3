//! How a controller build embeds a blob: `include_bytes!` puts it in flash (here: the binary's
//! read-only data), the firmware's compile-time sizes fix the scratch, and `boot` checks the
//! blob against them once. Build the blob first:
//!
//! ```text
//! target/release/mow-train export --run runs/demo --out runs/demo/policy.blob
//! MOW_BLOB=$PWD/runs/demo/policy.blob cargo run --release -p firmware-sim --example embed_blob
//! ```
//! (without MOW_BLOB it embeds an empty blob, and shows the refusal at boot).

use firmware_sim::core::ControlLoop;

static BLOB: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/example.blob"));

fn main() {
    let mut fw = match ControlLoop::<348, 17, 64, 8>::boot(BLOB) {
        Ok(fw) => fw,
        Err(e) => {
            eprintln!("refusing to boot: {e}");
            std::process::exit(2);
        }
    };
    let sensors = [0.1f32; 348];
    let mut actuators = [0.0f32; 17];
    let y = fw.tick(&sensors, &mut actuators).to_vec();
    println!("booted a {}-byte blob; first command {:?}; monitor Y = {:?}", BLOB.len(), &actuators[..4], y);
}
