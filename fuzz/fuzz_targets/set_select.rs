//! A set of policies (format 2/3) from bytes, then selection by arbitrary preferences and
//! indices: the first 64 bytes are the preferences and indices, the rest the blob.
#![no_main]
use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let (head, blob) = data.split_at(data.len().min(64));
    let Ok(mut p) = common::P::from_blob(blob) else { return };
    let k = p.num_objectives();
    let prefs: Vec<f32> = common::floats(head).collect();
    for (i, w) in prefs.chunks(k.max(1)).enumerate() {
        let _ = p.select(w);
        let _ = p.select_index(head.get(i).copied().unwrap_or(0) as usize);
        let _ = p.set_preference(w);
        let _ = p.preference();
        let _ = p.evaluated(p.selected());
    }
    common::exercise(&mut p, head);
});
