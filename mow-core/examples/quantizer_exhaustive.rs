//! Checks `round_clamp` against libm's `roundf` and the clamp (`round_clamp_reference`) on
//! every f32 bit pattern, then `InputQuantizer` against `quantize_input` on every f32 bit
//! pattern (both signs, NaNs included) for the given scales (default: the demo int8 blob's kind of scale, 10/127, and
//! three others). Run by hand; about 20 s per scale in release:
//!
//! ```sh
//! cargo run --release -p mow-core --example quantizer_exhaustive -- 0.0787 1e-3 1 3
//! ```
use mow_core::quant::{InputQuantizer, quantize_input, round_clamp, round_clamp_reference};

fn main() {
    let scales: Vec<f32> = std::env::args().skip(1).map(|a| a.parse().expect("a scale")).collect();
    let scales = if scales.is_empty() { vec![10.0 / 127.0, 1e-3, 1.0, 3.0] } else { scales };
    let mut bad = 0u64;
    for bits in 0..=u32::MAX {
        let q = f32::from_bits(bits);
        if round_clamp(q) != round_clamp_reference(q) {
            if bad < 10 {
                println!("MISMATCH round_clamp {q:e} ({bits:#x}): {} vs {}", round_clamp(q), round_clamp_reference(q));
            }
            bad += 1;
        }
    }
    println!("round_clamp: 4294967296 bit patterns, {bad} mismatches");
    for scale in scales {
        let q = InputQuantizer::new(scale);
        let mut n = 0u64;
        for bits in 0..=u32::MAX {
            let x = f32::from_bits(bits);
            if q.quantize(x) != quantize_input(x, scale) {
                if bad < 10 {
                    println!(
                        "MISMATCH scale {scale:e}: x {x:e} ({bits:#x}) {} vs {}",
                        q.quantize(x),
                        quantize_input(x, scale)
                    );
                }
                bad += 1;
            }
            n += 1;
        }
        println!("scale {scale:e} ({:#x}): {n} bit patterns, {bad} mismatches so far", scale.to_bits());
    }
    std::process::exit(if bad == 0 { 0 } else { 1 });
}
