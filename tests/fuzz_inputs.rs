//! Bounded mutation fuzzing of every file reader: the scene parser and its checks (plain and
//! shear scenes), the LIGGGHTS dump, thermo-log and loop-line readers, the timeseries reader and
//! `model fit`'s summary reader. Each mutates a valid input a fixed number of times from a fixed
//! seed (ChaCha8, so a failure reproduces) with edits a user or a broken file makes: a number
//! replaced by an extreme one, a line deleted, doubled or swapped, the text cut short, a stray
//! token inserted. Every result must be `Ok` with finite values or an error with a message; a
//! panic fails the test with the input that caused it. What the loops found is kept as named
//! regression cases below them.
use granalign::scenarios::liggghts::dump::{read_dump_custom, read_loop_runs, read_thermo_log};
use granalign::scenarios::scene::Scene;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

const EXTREMES: &[&str] = &[
    "0", "-0", "-1", "1e-300", "5e-324", "1e300", "1.7976931348623157e308", "-1e300", "nan", "inf", "-inf", "1e999", "18446744073709551616", "9007199254740993", "0.5", "-7.5e-4", "1e-9", "1e9", "2",
];
const JUNK: &[&str] = &["[", "]", "=", "\"", ",", "\n", "[[particle]]", "[shear]", "ITEM: TIMESTEP", "ITEM: ATOMS id x", "Step", "Loop time of", "{", "}", ":", "null", "true", " ", "#", "\u{0}", "é"];

/// The spans of numerals in `text` (a digit, or a sign or dot before one, then digits, dots,
/// exponents).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() || ((b[i] == b'-' || b[i] == b'.') && b.get(i + 1).is_some_and(|c| c.is_ascii_digit()));
        if starts && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'[')) {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.' || b[i] == b'e' || b[i] == b'E' || ((b[i] == b'-' || b[i] == b'+') && (b[i - 1] == b'e' || b[i - 1] == b'E'))) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// `text` with one to three random edits.
fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut t = text.to_string();
    for _ in 0..rng.random_range(1..=3) {
        let kind = rng.random_range(0..10);
        match kind {
            // Most edits replace a number: the values a scene or file gets wrong.
            0..=4 => {
                let spans = numbers(&t);
                if let Some(&(a, b)) = spans.get(rng.random_range(0..spans.len().max(1))) {
                    let x = EXTREMES[rng.random_range(0..EXTREMES.len())];
                    t.replace_range(a..b, x);
                }
            }
            5 | 6 => {
                let mut lines: Vec<&str> = t.lines().collect();
                if lines.is_empty() {
                    continue;
                }
                let k = rng.random_range(0..lines.len());
                match kind {
                    5 => {
                        lines.remove(k);
                    }
                    _ => {
                        let j = rng.random_range(0..lines.len());
                        if rng.random_bool(0.5) {
                            lines.swap(k, j);
                        } else {
                            lines.insert(j, lines[k]);
                        }
                    }
                }
                t = lines.join("\n") + "\n";
            }
            7 => {
                let cut = rng.random_range(0..=t.len());
                let cut = (0..=cut).rev().find(|&c| t.is_char_boundary(c)).unwrap_or(0);
                t.truncate(cut);
            }
            _ => {
                let at = rng.random_range(0..=t.len());
                let at = (0..=at).rev().find(|&c| t.is_char_boundary(c)).unwrap_or(0);
                t.insert_str(at, JUNK[rng.random_range(0..JUNK.len())]);
            }
        }
    }
    t
}

/// Run `check` on `cases` mutations of `base` (seed `seed`); a panic names the input. `check`
/// says whether the input was accepted; both outcomes must be common (at least a twentieth of
/// the cases each), or the mutations would not test what they are meant to.
fn fuzz(base: &str, seed: u64, cases: usize, check: impl Fn(&str) -> bool) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut accepted = 0;
    for k in 0..cases {
        let text = mutate(base, &mut rng);
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&text))) {
            Ok(ok) => accepted += usize::from(ok),
            Err(_) => panic!("case {k} of seed {seed} panicked on this input:\n{text}"),
        }
    }
    assert!(accepted >= cases / 20 && cases - accepted >= cases / 20, "seed {seed}: {accepted} of {cases} mutated inputs accepted");
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A plain scene: parse and build; an accepted one has a finite positive step and finite,
/// positive radii and masses.
fn check_plain(text: &str) -> bool {
    match Scene::from_toml(text).and_then(|s| s.build()) {
        Ok((sim, choice)) => {
            assert!(choice.dt.is_finite() && choice.dt > 0.0 && choice.t_c.is_finite(), "accepted with dt {} t_c {}", choice.dt, choice.t_c);
            assert!(sim.spheres.radius.iter().all(|r| r.is_finite() && *r > 0.0), "a radius is not finite and positive");
            assert!(sim.spheres.x.iter().chain(&sim.spheres.v).all(|p| p.is_finite()), "a position or velocity is not finite");
            true
        }
        Err(e) => {
            assert!(!e.to_string().trim().is_empty(), "an empty message");
            false
        }
    }
}

/// A shear scene: parse and check (no preparation).
fn check_shear(text: &str) -> bool {
    match Scene::from_toml(text).and_then(|s| s.shear_checked().map(|_| ())) {
        Ok(()) => true,
        Err(e) => {
            assert!(!e.to_string().trim().is_empty(), "an empty message");
            false
        }
    }
}

const PLAIN: &str = r#"
[domain]
lo = [-0.01, -0.01, -0.01]
hi = [0.01, 0.01, 0.01]
gravity = [0.0, 0.0, -9.81]
[material]
density = 2500.0
[contact]
law = "paper"
mu = 0.5
[time]
steps = 1000
[output]
every = 100
[[template]]
name = "rod"
spheres = [[-7.5e-4, 0.0, 0.0, 7.5e-4], [7.5e-4, 0.0, 0.0, 7.5e-4]]
mass = 8.8e-6
inertia = [2.0e-12, 7.0e-12, 7.0e-12]
[[template]]
name = "r6"
shape_ratio = 0.6
sphere_diameter = 1.5e-3
[[particle]]
radius = 7.5e-4
x = [-8.0e-4, 0.0, 0.0]
v = [0.25, 0.0, 0.0]
[[particle]]
template = "rod"
x = [3.0e-3, 0.0, 0.0]
v = [-0.25, 0.0, 0.0]
q = [1.0, 0.0, 0.0, 0.0]
[[particle]]
template = "r6"
x = [0.0, 5.0e-3, 0.0]
"#;

#[test]
fn mutated_plain_scenes_are_built_or_refused() {
    check_plain(PLAIN);
    Scene::from_toml(PLAIN).unwrap().build().unwrap();
    fuzz(PLAIN, 1, 1500, check_plain);
}

#[test]
fn mutated_shear_scenes_are_checked_or_refused() {
    let base = std::fs::read_to_string(root().join("validation/cases/quick_rods_liggghts.toml")).unwrap();
    Scene::from_toml(&base).unwrap().shear_checked().unwrap();
    fuzz(&base, 2, 1500, check_shear);
}

/// Arbitrary bytes (not a mutation of anything) as a scene.
#[test]
fn random_text_is_refused_as_a_scene() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..2000 {
        let n = rng.random_range(0..200);
        let text: String = (0..n).map(|_| JUNK[rng.random_range(0..JUNK.len())].chars().next().unwrap_or('x')).collect();
        assert!(!check_plain(&text), "random text accepted as a scene: {text:?}");
    }
}

/// How many words of `text` spell a non-finite number (nan, inf, in any case and sign): the
/// dump and log readers read LIGGGHTS's `nan` and `inf` as such (a run that blew up prints them;
/// `validate` then fails the row, tests/validation_liggghts.rs), and nothing else as non-finite.
fn spelled_non_finite(text: &str) -> usize {
    text.split_whitespace().filter(|w| {
        let w = w.to_ascii_lowercase();
        w.contains("nan") || w.contains("inf")
    }).count()
}

/// The first `n` lines of a committed file.
fn head(path: &str, n: usize) -> String {
    std::fs::read_to_string(root().join(path)).unwrap().lines().take(n).map(|l| format!("{l}\n")).collect()
}

#[test]
fn mutated_dumps_are_read_or_refused_with_a_line() {
    // Three frames of two atoms (9 + 2 lines a frame).
    let base = head("validation/liggghts/head_on/dump.every10.liggghts", 33);
    assert_eq!(read_dump_custom(&base).unwrap().len(), 3);
    fuzz(&base, 4, 4000, |t| match read_dump_custom(t) {
        Ok(frames) => {
            for f in &frames {
                assert!(f.rows.iter().all(|r| r.len() == f.columns.len()), "a row of the wrong length");
            }
            let bad = frames.iter().flat_map(|f| f.rows.iter().flatten()).filter(|v| !v.is_finite()).count();
            assert!(bad <= spelled_non_finite(t), "{bad} non-finite values read from {} tokens nan or inf", spelled_non_finite(t));
            true
        }
        Err(e) => {
            assert!(e.line().is_some() && !e.to_string().is_empty());
            false
        }
    });
}

#[test]
fn mutated_logs_are_read_or_refused() {
    let base = std::fs::read_to_string(root().join("validation/liggghts/head_on/log.liggghts")).unwrap();
    assert!(!read_thermo_log(&base).unwrap().is_empty() && !read_loop_runs(&base).unwrap().is_empty());
    fuzz(&base, 5, 3000, |t| {
        let thermo = read_thermo_log(t);
        if let Ok(blocks) = &thermo {
            for b in blocks {
                assert!(b.rows.iter().all(|r| r.len() == b.columns.len()));
            }
            let bad = blocks.iter().flat_map(|b| b.rows.iter().flatten()).filter(|v| !v.is_finite()).count();
            assert!(bad <= spelled_non_finite(t), "{bad} non-finite thermo values from {} tokens nan or inf", spelled_non_finite(t));
        }
        if let Ok(runs) = read_loop_runs(t) {
            assert!(runs.iter().all(|r| r.wall_s.is_finite() && r.wall_s >= 0.0), "a loop time {runs:?} accepted");
        }
        thermo.is_ok()
    });
}

#[test]
fn mutated_timeseries_are_read_or_refused() {
    let base = head("validation/liggghts/quick_rods/granalign_timeseries.csv", 12);
    assert_eq!(granalign::scenarios::observe_shear::read_timeseries(&base).unwrap().len(), 11);
    fuzz(&base, 6, 3000, |t| match granalign::scenarios::observe_shear::read_timeseries(t) {
        Ok(rows) => {
            assert!(rows.iter().all(|r| r.time.is_finite() && r.strain.is_finite()), "a non-finite time or strain accepted");
            true
        }
        Err(e) => {
            assert!(!e.is_empty());
            false
        }
    });
}

/// A valid summary of two legs, as a shear run writes it.
fn summary() -> String {
    let leg = |d: f64| {
        let mut v = serde_json::json!({ "direction": d, "steady": true });
        for (k, name) in ["A11", "A22", "A33", "A12", "A13", "A23"].iter().enumerate() {
            let (mean, se) = ([0.6, 0.15, 0.25, 0.0, 0.1 * d, 0.0][k], 0.004 + 0.001 * k as f64);
            v[*name] = serde_json::json!({ "mean": mean, "se": se });
        }
        v
    };
    serde_json::to_string_pretty(&serde_json::json!({ "rg": 0.6, "pressure": 900.0, "legs": [leg(1.0), leg(-1.0)] })).unwrap()
}

#[test]
fn mutated_summaries_are_fitted_or_refused() {
    use granalign::model::cli::{execute, ModelCommand};
    let dir = std::env::temp_dir().join(format!("granalign-fuzz-summary-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("summary.json");
    let fit = |text: &str| {
        std::fs::write(&p, text).unwrap();
        execute(&ModelCommand::Fit { summary: p.clone(), json: true, weighted: false, bootstrap: None, seed: 1 })
    };
    let good = fit(&summary()).unwrap();
    assert!(good.contains("\"joint\""), "{good}");
    fuzz(&summary(), 7, 600, |t| match fit(t) {
        Ok(out) => {
            // serde_json writes a non-finite number as null: the joint fit's numbers must be there.
            let v: serde_json::Value = serde_json::from_str(&out).unwrap();
            let j = &v["joint"];
            assert!(j["residual_norm"].as_f64().is_some_and(f64::is_finite), "a non-finite fit accepted: {out}");
            assert!(j["model_A"].as_array().is_some_and(|a| a.iter().flat_map(|m| m.as_array().into_iter().flatten()).flat_map(|r| r.as_array().into_iter().flatten()).all(|x| x.as_f64().is_some_and(f64::is_finite))), "{out}");
            true
        }
        Err(e) => {
            assert!(!e.to_string().is_empty());
            false
        }
    });
    let _ = std::fs::remove_dir_all(&dir);
}

// Regression cases: what the loops above found, kept by name.

/// Seed 4, case 11: a dump value spelled `-inf` is read as such (LIGGGHTS prints it when a run
/// blows up; `validate` fails the row that meets it). A numeral past the range of an f64, which
/// Rust's parser reads as infinity too, is refused naming its line: LIGGGHTS never writes one.
#[test]
fn a_dump_reads_spelled_infinities_and_refuses_overflowing_numerals() {
    let base = head("validation/liggghts/head_on/dump.every10.liggghts", 11);
    let row = base.lines().nth(10).unwrap().to_string();
    let radius = row.split_whitespace().nth(11).unwrap().to_string();
    let spelled = base.replace(&row, &row.replacen(&radius, "-inf", 1));
    let frames = read_dump_custom(&spelled).unwrap();
    assert_eq!(frames[0].rows[1][11], f64::NEG_INFINITY);
    let e = read_dump_custom(&base.replace(&row, &row.replacen(&radius, "1e999", 1))).unwrap_err();
    assert_eq!(e.line(), Some(11), "{e}");
    assert!(e.to_string().contains("\"1e999\"") && e.to_string().contains("radius"), "{e}");
}

/// Seed 5, case 29: the same for a thermo table; and a "Loop time" whose time is not a finite
/// number of seconds is unreadable (its rate would be NaN or infinite).
#[test]
fn a_log_reads_spelled_infinities_and_refuses_bad_loop_times() {
    let log = "    Step    Atoms         KinEng \n       0        2  nan \n     100        2  1e999 \nLoop time of 0.01 on 1 procs for 100 steps with 2 atoms\n";
    let e = read_thermo_log(log).unwrap_err();
    assert_eq!(e.line(), Some(3), "{e}");
    assert!(read_thermo_log(&log.replace("1e999", "2.5e-07")).unwrap()[0].rows[0][2].is_nan());
    for t in ["nan", "inf", "-1", "1e999"] {
        let line = format!("Loop time of {t} on 1 procs for 100 steps with 2 atoms");
        assert!(read_loop_runs(&line).is_err(), "{t}");
    }
    assert_eq!(read_loop_runs("Loop time of 0.01 on 1 procs for 100 steps with 2 atoms").unwrap()[0].wall_s, 0.01);
}

/// Seed 6: a timeseries value `nan` or `inf` was read as one (the writer never writes them), and
/// a negative or fractional step was cast to a u64 without a word; each is refused naming the
/// line and the column.
#[test]
fn a_timeseries_refuses_non_finite_values_and_bad_steps() {
    let base = head("validation/liggghts/quick_rods/granalign_timeseries.csv", 3);
    let row = base.lines().nth(1).unwrap().to_string();
    let with = |k: usize, v: &str| {
        let mut f: Vec<&str> = row.split(',').collect();
        f[k] = v;
        base.replace(&row, &f.join(","))
    };
    for (k, v, name) in [(1, "nan", "time"), (2, "inf", "strain"), (0, "-100", "step"), (0, "1.5", "step"), (32, "1e300", "core_grains")] {
        let e = granalign::scenarios::observe_shear::read_timeseries(&with(k, v)).unwrap_err();
        assert!(e.contains("line 2") && e.contains(&format!("({name})")), "{name} = {v}: {e}");
    }
    // An empty mu_eff is the writer's undefined one.
    assert!(granalign::scenarios::observe_shear::read_timeseries(&with(6, "")).unwrap()[0].mu_eff.is_nan());
}

/// A committed shear-box start (`state.json`, read by `validate` and the bench): mutated, it is
/// read or refused with the file named, never a panic. (Whatever is read is finite: serde_json
/// refuses `nan`, `inf` and overflowing numerals such as `1e999`, which the mutations insert.)
#[test]
fn mutated_box_states_are_read_or_refused() {
    use granalign::scenarios::liggghts::shear_box::read_state;
    let base = std::fs::read_to_string(root().join("validation/liggghts/shear_box/state.json")).unwrap();
    let dir = std::env::temp_dir().join(format!("granalign-fuzz-state-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("state.json");
    fuzz(&base, 11, 300, |text| {
        std::fs::write(&file, text).unwrap();
        match read_state(&file) {
            Ok(_) => true,
            Err(e) => {
                assert!(e.contains("state.json"), "the error does not name the file: {e}");
                false
            }
        }
    });
    std::fs::remove_dir_all(&dir).ok();
}

/// Checkpoints (`granalign resume`): a real one, mutated byte by byte, cut short, or padded,
/// with and without its frame's hash made to match again (so the decoder behind the hash is
/// exercised too), is read or refused with a message; never a panic or an allocation the size
/// of a corrupt length.
#[test]
fn mutated_checkpoints_are_read_or_refused() {
    use granalign::scenarios::checkpoint::{read, seal, unseal, RunOptions};
    use granalign::scenarios::run::{run_plain_with, PlainState};
    let dir = std::env::temp_dir().join(format!("granalign-fuzz-ckpt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = Scene::from_toml(&std::fs::read_to_string(root().join("validation/cases/two_rods.toml")).unwrap()).unwrap();
    let r = run_plain_with(&scene, &dir.join("run"), &RunOptions { quiet: true, stop_after_steps: Some(600) });
    assert!(matches!(r, Err(granalign::scenarios::error::RunError::Interrupted { .. })), "the run should have stopped at a checkpoint");
    let ckpt = std::fs::read_dir(dir.join("run/checkpoint")).unwrap().filter_map(|e| e.ok()).map(|e| e.path()).find(|p| p.extension().is_some_and(|x| x == "ckpt")).expect("a checkpoint");
    let good = std::fs::read(&ckpt).unwrap();
    let payload = unseal(&good).unwrap().to_vec();
    assert!(read::<PlainState>(&ckpt).is_ok(), "the checkpoint as written must read back");
    let file = dir.join("mutated.ckpt");
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let (mut accepted, cases) = (0, 400);
    for k in 0..cases {
        let mut p = payload.clone();
        for _ in 0..rng.random_range(1..=4) {
            let at = rng.random_range(0..p.len());
            match rng.random_range(0..4) {
                0 => p[at] ^= 1 << rng.random_range(0..8),
                1 => p[at] = [0x00, 0xff, 0x7f, 0x80][rng.random_range(0..4)],
                2 => p.truncate(at),
                _ => p.insert(at, rng.random::<u8>()),
            }
            if p.is_empty() {
                p.push(0);
            }
        }
        let mut bytes = seal(&p);
        if k % 4 == 0 {
            // The frame's hash left as it was: the damage itself must be caught.
            bytes = seal(&payload);
            let at = rng.random_range(0..bytes.len());
            bytes[at] ^= 0x5a;
        }
        std::fs::write(&file, &bytes).unwrap();
        match std::panic::catch_unwind(|| read::<PlainState>(&file)) {
            Ok(Ok(_)) => accepted += 1,
            Ok(Err(e)) => assert!(e.to_string().contains("checkpoint"), "case {k}: the refusal does not say what it read: {e}"),
            Err(_) => panic!("case {k}: reading a mutated checkpoint panicked"),
        }
    }
    // Most re-sealed damage must be refused by the decoder (a flipped bit inside a number can
    // still decode); every unsealed one by the frame.
    assert!(accepted < cases / 2, "{accepted} of {cases} mutated checkpoints accepted");
    std::fs::remove_dir_all(&dir).ok();
}
