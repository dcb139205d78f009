//! Bad input to the LIGGGHTS interop commands (`bench`, `liggghts-deck`): each gets an error
//! naming the option or field and the limit, before any long work, and leaves no partial output
//! or working directory behind.
use granalign::scenarios::liggghts::deck::{deck_text, write_deck};
use granalign::scenarios::scene::Scene;
use granalign::scenarios::validate;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh, empty directory for one test.
fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granalign-interop-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// validation/cases/quick_rods_liggghts.toml shrunk to prepare in seconds (120 rods, one strain
/// unit per leg), with `edit` applied to its text.
fn tiny_shear_scene(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let val = validate::validation_dir().unwrap();
    let text = std::fs::read_to_string(val.join("cases/quick_rods_liggghts.toml")).unwrap();
    let mut t = text;
    for (a, b) in [("grains = 250", "grains = 120"), ("strain_forward = 20.0", "strain_forward = 1.0"), ("strain_reverse = 10.0", "strain_reverse = 1.0"), ("every = 100", "every = 20"), ("profile_every = 10", "profile_every = 5")] {
        assert!(t.contains(a), "the quick rod case changed: no `{a}`");
        t = t.replace(a, b);
    }
    let p = dir.join(name);
    std::fs::write(&p, edit(t)).unwrap();
    p
}

/// `granalign bench ARGS` with TMPDIR = `tmp` (where the bench makes its working directory).
fn bench(args: &[&str], tmp: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granalign")).arg("bench").args(args).env("TMPDIR", tmp).output().unwrap()
}

/// The stderr of a command refused as bad input (exit 2).
fn refused(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(2), "stdout: {}\nstderr: {}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The stderr of a command that failed after its input was accepted (exit 1).
fn failed(o: &Output) -> String {
    assert_eq!(o.status.code(), Some(1), "stdout: {}\nstderr: {}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// No `granalign-bench-*` working directory is left in `tmp`.
fn no_work_dir_left(tmp: &Path) {
    let left: Vec<String> = std::fs::read_dir(tmp).unwrap().filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.starts_with("granalign-bench-")).collect();
    assert!(left.is_empty(), "left behind in {}: {left:?}", tmp.display());
}

/// `--steps` and `--repeats` past their limits (the u64 maximum ran for ever) are refused,
/// naming the option and the limit.
#[test]
fn bench_refuses_counts_past_the_limits() {
    let tmp = scratch("bench-counts");
    for (flag, value, limit) in [("--steps", "18446744073709551615", "1e7"), ("--steps", "10000001", "1e7"), ("--repeats", "18446744073709551615", "100"), ("--repeats", "101", "100")] {
        let e = refused(&bench(&["--quick", flag, value], &tmp));
        assert!(e.contains(&format!("{flag} {value}")) && e.contains(&format!("at most {limit}")), "{flag} {value}: {e}");
    }
    no_work_dir_left(&tmp);
    let _ = std::fs::remove_dir_all(&tmp);
}

/// The bench checks the scene's time step as `granalign run` does (Scene::shear_checked and
/// scene::step_for_grains), before the preparation: dt = 5e-5 s is past t_c/10 (it ran and
/// printed timings), 1e-3 s blew up in the preparation, 1e-9 s finer than t_c/1e4 (it ran for
/// ever).
#[test]
fn bench_checks_the_step_as_a_run_does() {
    let tmp = scratch("bench-dt");
    for (dt, what) in [("5e-5", "past the stability limit"), ("1e-3", "past the stability limit"), ("1e-9", "finer than the finest step")] {
        let scene = tiny_shear_scene(&tmp, &format!("dt_{dt}.toml"), |t| {
            let line = t.lines().find(|l| l.starts_with("dt =")).unwrap().to_string();
            t.replace(&line, &format!("dt = {dt}"))
        });
        let e = refused(&bench(&["--quick", "--steps", "20", "--scene", scene.to_str().unwrap()], &tmp));
        assert!(e.contains(&format!("time.dt = {dt} s")) && e.contains(what), "dt = {dt}: {e}");
        // A granalign run of the same scene refuses it with the same words.
        let o = Command::new(env!("CARGO_BIN_EXE_granalign")).args(["run", "--quiet", "--out"]).arg(tmp.join("run_out")).arg(&scene).output().unwrap();
        let r = refused(&o);
        assert!(r.contains(what), "run, dt = {dt}: {r}");
    }
    no_work_dir_left(&tmp);
    let _ = std::fs::remove_dir_all(&tmp);
}

/// With --vs-liggghts, a scene LIGGGHTS would run differently is refused before anything runs:
/// time.rotation = "no-squish" (LIGGGHTS's fix multisphere has only its own rotation step) and
/// a law the shear-box deck cannot write, each naming the field.
#[test]
fn bench_vs_liggghts_refuses_what_liggghts_runs_differently() {
    let tmp = scratch("bench-rotation");
    let ns = tiny_shear_scene(&tmp, "ns.toml", |t| t.replace("rotation = \"liggghts\"", "rotation = \"no-squish\""));
    let e = refused(&bench(&["--vs-liggghts", "--quick", "--steps", "20", "--scene", ns.to_str().unwrap()], &tmp));
    assert!(e.contains("time.rotation = \"no-squish\""), "{e}");
    let pr = tiny_shear_scene(&tmp, "pr.toml", |t| t.replace("tangential = \"project\"", "tangential = \"project-reset\""));
    let e = refused(&bench(&["--vs-liggghts", "--quick", "--steps", "20", "--scene", pr.to_str().unwrap()], &tmp));
    assert!(e.contains("contact.tangential") && e.contains("\"project\""), "{e}");
    no_work_dir_left(&tmp);
    let _ = std::fs::remove_dir_all(&tmp);
}

/// A `--liggghts` that is not LIGGGHTS fails at once, naming the option (it failed only after the
/// preparation and a granalign run, as "LIGGGHTS (1 ranks) failed: exit status: 1" or "no loop
/// time in ..."); a LIGGGHTS run that fails later names it too; no working directory is left.
#[test]
fn bench_checks_the_liggghts_executable_first_and_cleans_up() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = scratch("bench-exe");
    let scene = tiny_shear_scene(&tmp, "tiny.toml", |t| t);
    let s = scene.to_str().unwrap();
    let missing = tmp.join("no-such-liggghts");
    for (exe, what) in [("/bin/false", "failed"), ("/bin/true", "is not LIGGGHTS"), (missing.to_str().unwrap(), "cannot run it")] {
        let e = refused(&bench(&["--vs-liggghts", "--quick", "--steps", "20", "--liggghts", exe, "--scene", s], &tmp));
        assert!(e.contains(&format!("--liggghts {exe}")) && e.contains(what), "{exe}: {e}");
        assert!(!e.contains("granalign bench: granalign"), "{exe}: granalign ran before the check: {e}");
        no_work_dir_left(&tmp);
    }
    // An executable that answers the check like LIGGGHTS but fails on the deck: named, cleaned up.
    let fake = tmp.join("fake-liggghts");
    std::fs::write(&fake, "#!/bin/sh\nif [ \"$6\" = probe.in ]; then echo 'LIGGGHTS (Version fake)'; echo granalign-bench-probe-ok; exit 0; fi\necho 'ERROR: fake' >&2\nexit 3\n").unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let e = failed(&bench(&["--vs-liggghts", "--quick", "--steps", "20", "--liggghts", fake.to_str().unwrap(), "--scene", s], &tmp));
    assert!(e.contains(&format!("LIGGGHTS (--liggghts {}, 1 rank) failed", fake.display())) && e.contains("ERROR: fake"), "{e}");
    no_work_dir_left(&tmp);
    let _ = std::fs::remove_dir_all(&tmp);
}

/// `--tile N` runs N x N copies of the prepared start: 0 and past 32 are refused naming the
/// option and its range, and `--tile 2` times 4 times the spheres of the scene as it is.
#[test]
fn bench_tiles_the_start() {
    let tmp = scratch("bench-tile");
    let scene = tiny_shear_scene(&tmp, "tiny.toml", |t| t);
    let s = scene.to_str().unwrap();
    for value in ["0", "33"] {
        let e = refused(&bench(&["--quick", "--steps", "20", "--tile", value, "--scene", s], &tmp));
        assert!(e.contains(&format!("--tile {value}")) && e.contains("from 1") && e.contains("to 32"), "--tile {value}: {e}");
    }
    let spheres = |tile: &str| -> Vec<u64> {
        let o = bench(&["--quick", "--json", "--steps", "20", "--tile", tile, "--scene", s], &tmp);
        assert!(o.status.success(), "--tile {tile}: {}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["runs"].as_array().unwrap().iter().map(|r| r["spheres"].as_u64().unwrap()).collect()
    };
    let (one, four) = (spheres("1"), spheres("2"));
    assert!(!one.is_empty() && one.len() == four.len());
    for (a, b) in one.iter().zip(&four) {
        assert_eq!(*b, 4 * a, "--tile 2 ran {b} spheres against {a} untiled");
    }
    no_work_dir_left(&tmp);
    let _ = std::fs::remove_dir_all(&tmp);
}

/// `bench --json` without --vs-liggghts has no LIGGGHTS keys (they were null) and no null at all.
#[test]
fn bench_json_without_liggghts_omits_its_keys() {
    let tmp = scratch("bench-json");
    let scene = tiny_shear_scene(&tmp, "tiny.toml", |t| t);
    let o = bench(&["--quick", "--json", "--steps", "20", "--scene", scene.to_str().unwrap()], &tmp);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(!text.contains("null"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["ratio_1", "ratio_2", "liggghts_speedup_2"] {
        assert!(v.get(key).is_none(), "{key} present without LIGGGHTS: {text}");
    }
    for key in ["scene", "runs", "speedup_2", "machine_speedup_2", "machine_stream_speedup_2"] {
        assert!(v.get(key).is_some(), "{key} missing: {text}");
    }
    no_work_dir_left(&tmp);
    let _ = std::fs::remove_dir_all(&tmp);
}

/// Two rods in a closed 2 cm box (validation/cases/two_rods.toml's kind), template named `rod`.
const RODS: &str = r#"
[domain]
lo = [-0.01, -0.01, -0.01]
hi = [0.01, 0.01, 0.01]
[contact]
law = "liggghts-hertz"
tangential = "project"
tensile = "allow"
[time]
steps = 100
dt = 1e-6
rotation = "liggghts"
[[template]]
name = "rod"
shape_ratio = 0.6
[[particle]]
template = "rod"
x = [0.0, 0.0, 0.004]
[[particle]]
template = "rod"
x = [0.0, 0.0, -0.004]
v = [0.0, 0.0, 0.1]
"#;

/// A template name becomes a file name in --out and a LIGGGHTS word: one that would write outside
/// --out ("../escape"), into a subfolder ("sub/dir", which failed after in.deck was written), give
/// a deck LIGGGHTS rejects ("my rod", "a#b") or a hidden file ("") is refused naming
/// template[0].name, and nothing is written. (The scene may refuse such names itself; the deck
/// writer checks again, so the names are set here past the scene file.)
#[test]
fn deck_refuses_template_names_that_are_not_plain_words() {
    let base = Scene::from_toml(RODS).unwrap();
    let root = scratch("deck-names");
    for bad in ["../escape", "sub/dir", "my rod", "a#b", "", "rod.x", "r\u{e9}"] {
        let mut scene = base.clone();
        scene.templates[0].name = bad.to_string();
        scene.particles.iter_mut().for_each(|p| p.template = Some(bad.to_string()));
        let out = root.join("out");
        let e = write_deck(&scene, &out).err().unwrap_or_else(|| panic!("{bad:?}: no error")).to_string();
        assert!(e.contains("template[0].name"), "{bad:?}: {e}");
        let written: Vec<_> = if out.exists() { std::fs::read_dir(&out).unwrap().collect() } else { Vec::new() };
        assert!(written.is_empty(), "{bad:?}: wrote {written:?}");
        assert!(!root.join("escape.multisphere").exists(), "{bad:?}: wrote outside --out");
        assert!(deck_text(&scene).is_err());
    }
    // The plain names pass.
    for good in ["rod", "rod_x", "Rod-2"] {
        let mut scene = base.clone();
        scene.templates[0].name = good.to_string();
        scene.particles.iter_mut().for_each(|p| p.template = Some(good.to_string()));
        let out = root.join(good);
        write_deck(&scene, &out).unwrap();
        assert!(out.join("in.deck").exists() && out.join(format!("{good}.multisphere")).exists());
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// `--out` naming a regular file: "exists and is not a directory" (it said "cannot create afile:
/// File exists").
#[test]
fn deck_out_that_is_a_file_is_named() {
    let root = scratch("deck-out");
    let f = root.join("afile");
    std::fs::write(&f, "keep").unwrap();
    let scene = root.join("rods.toml");
    std::fs::write(&scene, RODS).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_granalign")).arg("liggghts-deck").arg(&scene).arg("--out").arg(&f).output().unwrap();
    let e = refused(&o);
    assert!(e.contains(&format!("--out {}", f.display())) && e.contains("not a directory"), "{e}");
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "keep");
    let _ = std::fs::remove_dir_all(&root);
}

const ON_HI: &str = r#"
[domain]
lo = [-0.01, -0.01, -0.01]
hi = [0.01, 0.01, 0.01]
periodic = [PERIODIC]
[contact]
law = "liggghts-hertz"
[time]
steps = 100
dt = 1e-6
[output]
every = 50
[[particle]]
radius = 7.5e-4
x = [0.0, 0.0015, 0.0]
[[particle]]
radius = 7.5e-4
x = [0.01, 0.0, 0.0]
v = [0.1, 0, 0]
"#;

/// A sphere exactly on domain.hi: inside for granalign, outside LIGGGHTS's [lo, hi) box (the deck
/// created 0 atoms there). Along a periodic axis the deck writes its image at domain.lo (and
/// LIGGGHTS, when installed, creates both atoms); along a non-periodic one it is refused, naming
/// particle[1].x and the axis.
#[test]
fn deck_wraps_a_sphere_on_hi_or_refuses_it() {
    let periodic = Scene::from_toml(&ON_HI.replace("PERIODIC", "true, true, true")).unwrap();
    periodic.build().expect("granalign accepts a centre on hi");
    let deck = deck_text(&periodic).unwrap().deck;
    assert!(deck.contains("create_atoms    1 single -1e-2 0e0 0e0 units box"), "{deck}");
    assert!(!deck.contains("single 1e-2"), "{deck}");
    if validate::find_liggghts().is_some() {
        let out = scratch("deck-onhi");
        write_deck(&periodic, &out).unwrap();
        validate::run_liggghts(&out).unwrap();
        let log = std::fs::read_to_string(out.join("log.liggghts")).unwrap();
        assert_eq!(log.lines().filter(|l| l.trim() == "Created 1 atoms").count(), 2, "{log}");
        let _ = std::fs::remove_dir_all(&out);
    }
    // Only the x axis periodic: the sphere on hi along x is wrapped, fine.
    let x_only = Scene::from_toml(&ON_HI.replace("PERIODIC", "true, false, false")).unwrap();
    assert!(deck_text(&x_only).unwrap().deck.contains("single -1e-2 0e0 0e0"));
    let closed = Scene::from_toml(&ON_HI.replace("PERIODIC", "false, false, false")).unwrap();
    closed.build().expect("granalign accepts a centre on hi");
    let e = deck_text(&closed).err().expect("refused").to_string();
    assert!(e.contains("particle[1].x") && e.contains("non-periodic axis x") && e.contains("domain.hi[0]"), "{e}");
    // A clump's centre of mass on hi along a non-periodic axis (z: the rod lies along x, so its
    // spheres' centres are on hi too, which granalign accepts): refused the same way.
    let rods = Scene::from_toml(&RODS.replace("x = [0.0, 0.0, 0.004]", "x = [0.0, 0.0, 0.01]")).unwrap();
    rods.build().expect("granalign accepts a centre of mass on hi");
    let e = deck_text(&rods).err().expect("refused").to_string();
    assert!(e.contains("particle[0].x") && e.contains("non-periodic axis z"), "{e}");
}
