//! Size and time of a shear run's checkpoint in the chosen format (postcard) against JSON
//! (serde_json with float_roundtrip), from a checkpoint a run wrote:
//!
//! ```text
//! GRANALIGN_STOP_AFTER_STEPS=1 granalign run scenarios/presets/paper-rods-0.6.toml --out /tmp/paper
//! cargo run --release --example checkpoint_format -- /tmp/paper
//! ```
//!
//! Prints the bytes and the encode and decode times (best of 5) of each, and whether each
//! reads back to the same bits (the postcard encoding of the read-back state is compared).
use granalign::engine::Simulation;
use granalign::scenarios::checkpoint::{self, Header};
use granalign::scenarios::shear_run::ShearProgress;
use std::time::Instant;

fn best_of<T>(n: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..n {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(v);
    }
    (best, out.unwrap())
}

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).expect("usage: checkpoint_format DIR (a shear run's --out with a checkpoint)"));
    let path = checkpoint::newest_checkpoint(&dir.join("checkpoint")).expect("no checkpoint in DIR/checkpoint");
    let (header, sim, state): (Header, Simulation, ShearProgress) = checkpoint::read(&path).unwrap();
    println!("{}: step {}, {} spheres, {} listed pairs", path.display(), header.step, sim.spheres.len(), sim.list.len());
    let (t_enc, bytes) = best_of(5, || checkpoint::encode(&header, &sim, &state).unwrap());
    let (t_dec, back) = best_of(5, || checkpoint::read::<ShearProgress>(&path).unwrap());
    let same = checkpoint::encode(&back.0, &back.1, &back.2).unwrap() == bytes;
    println!("postcard: {} bytes ({:.0} per sphere), encode {:.1} ms, read (hash and decode) {:.1} ms, same bits back: {same}", bytes.len(), bytes.len() as f64 / sim.spheres.len() as f64, 1e3 * t_enc, 1e3 * t_dec);
    // JSON of the engine state alone: the loop state holds NaN (an undefined mu_eff), which
    // JSON cannot hold (serde_json writes null and cannot read it back into an f64).
    let (t_enc, json) = best_of(5, || serde_json::to_vec(&sim).unwrap());
    let (t_dec, back) = best_of(5, || serde_json::from_slice::<Simulation>(&json).unwrap());
    let same = checkpoint::encode(&header, &back, &state).unwrap() == bytes;
    println!("JSON (engine state only): {} bytes ({:.0} per sphere), encode {:.1} ms, decode {:.1} ms, same bits back: {same}", json.len(), json.len() as f64 / sim.spheres.len() as f64, 1e3 * t_enc, 1e3 * t_dec);
    let nan_rows = state.rows.iter().filter(|r| !r.mu_eff.is_finite()).count();
    println!("rows with an undefined (NaN) mu_eff in this checkpoint: {nan_rows} of {}", state.rows.len());
}
