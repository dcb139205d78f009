//! Issue 5, case (e) `shear_box`: 48 r_g = 0.6 rods (7 spheres, exact union mass and inertia)
//! between two load-controlled sphere walls in a periodic x-y cell, sheared at V = 0.4 m/s under
//! P = 900 Pa with LIGGGHTS's `model hertz tangential history`, from the same committed state
//! in both engines (validation/liggghts/shear_box: state.json, in.deck, LIGGGHTS 3.8.0 outputs).
//! The comparison is `granalign validate`'s (scenarios/src/liggghts/shear_box.rs):
//! * every compared value within `validate::TOLERANCE` = 1e-6 of its scale at every step of the
//!   4000 (`SHEAR_BOX_HORIZON` = `SHEAR_BOX_STEPS`; measured 1.5e-13 to step 100, 3.7e-8 at 4000,
//!   round-off amplified by the flow's chaos). This needs LIGGGHTS's stretch lifetime (kept after
//!   separation until the next list rebuild, docs/validation.md difference 11): with the stretch
//!   reset at separation (`tangential = "project-reset"`) the run parts at step 18, which the
//!   negative controls check;
//! * LIGGGHTS's walls stay rigid (every wall sphere the same v_z and z shift, to 1e-12);
//! * mean wall normal and shear stress, mu_eff and mean kinetic energy over the 4000 steps
//!   within 2 combined standard errors of 8 block means (95% for independent runs).
//!
//! Needs no LIGGGHTS (committed data).
use granalign::scenarios::liggghts::shear_box::{case_e_rows, compare_steps, deck_text, BoxReference, BoxState, DeckOutput, Leg, SHEAR_BOX_HORIZON, SHEAR_BOX_STEPS};
use granalign::scenarios::validate;

fn dir() -> std::path::PathBuf {
    validate::validation_dir().expect("validation data").join("liggghts").join("shear_box")
}

#[test]
fn shear_box_agrees_step_by_step_then_statistically() {
    let (rows, cmp) = case_e_rows(&dir()).expect("comparison runs");
    print!("{}", validate::format_table(&rows));
    assert!(rows.len() >= 20);
    for r in &rows {
        assert!(r.pass, "shear_box: {} differs by {:?} (tolerance {:e}) at {}", r.quantity, r.diff, r.tol, r.at);
    }
    assert!(cmp.horizon >= SHEAR_BOX_HORIZON, "horizon {} below {SHEAR_BOX_HORIZON}", cmp.horizon);
    // Round-off grows through the flow's chaos (measured 1e-13 early, 4e-8 at the end): a per-step
    // difference of exactly zero everywhere would mean the comparison is not looking.
    assert!(cmp.per_step.iter().any(|(_, d)| *d > 1e-12), "no difference at all: the per-step comparison is not looking");
}

#[test]
fn shear_box_negative_controls_fail() {
    let d = dir();
    let reference = BoxReference::read(&d).unwrap();
    let base: BoxState = serde_json::from_str(&std::fs::read_to_string(d.join("state.json")).unwrap()).unwrap();
    // Each change must break the 1e-6 agreement within the first 20 steps.
    const STEPS: u64 = 20;
    let fails = |s: &BoxState, what: &str| {
        let c = compare_steps("shear_box", s, &reference, STEPS, STEPS, validate::TOLERANCE).unwrap();
        assert!(c.rows.iter().any(|r| !r.pass), "{what} not detected within {STEPS} steps");
        c.horizon
    };
    // The unchanged state passes these 20 steps (so the failures below are the changes').
    let c = compare_steps("shear_box", &base, &reference, STEPS, STEPS, validate::TOLERANCE).unwrap();
    assert!(c.rows.iter().all(|r| r.pass), "the committed state fails within {STEPS} steps");
    // LIGGGHTS's stretch lifetime: resetting the stretch at separation parts at step 18, where
    // atoms 248 and 422 touch again (they touched in steps 0-2) and LIGGGHTS reuses their old stretch.
    let mut s = base.clone();
    s.contact.tangential = Some(granalign::scenarios::scene::TangentialName::ProjectReset);
    assert_eq!(fails(&s, "stretch reset at separation"), 17, "the reset stretch should part exactly at step 18");
    // restitution 0.82 -> 0.8201 (damping about 1e-3 relative)
    let mut s = base.clone();
    s.contact.restitution = Some(0.8201);
    fails(&s, "restitution change");
    // the load on the walls 1% off (the wall normal motion)
    let mut s = base.clone();
    s.walls.iter_mut().for_each(|w| w.load *= 1.01);
    fails(&s, "load change");
    // wall mass doubled (what fix aveforce + fix move imply is the sum of the sphere masses)
    let mut s = base.clone();
    s.walls.iter_mut().for_each(|w| w.mass *= 2.0);
    fails(&s, "wall mass change");
}

#[test]
fn shear_box_deck_is_the_committed_one() {
    // The committed in.deck is what the generator writes for the committed state.json (so the
    // deck and the state granalign starts from cannot drift apart).
    let d = dir();
    let state: BoxState = serde_json::from_str(&std::fs::read_to_string(d.join("state.json")).unwrap()).unwrap();
    let legs = [Leg { steps: SHEAR_BOX_STEPS, vx: [state.walls[0].v[0], state.walls[1].v[0]] }];
    let (deck, tpl) = deck_text(&state, &legs, &DeckOutput { thermo_every: 1, body_every: 1, atom_every: 1, wall_avg_every: 0 }, "granalign case (e) shear_box: 48 r_g = 0.6 rods between two load-controlled sphere walls, sheared").unwrap();
    assert_eq!(deck, std::fs::read_to_string(d.join("in.deck")).unwrap());
    assert_eq!(tpl, std::fs::read_to_string(d.join("rod.multisphere")).unwrap());
    for key in ["fix             ms all multisphere allow_group_and_set yes", "move linear -2e-1 0e0 NULL", "aveforce NULL NULL", "neigh_modify    exclude group walls walls", "thermo_modify   norm no format float %.17g"] {
        assert!(deck.contains(key), "deck lacks {key}");
    }
}

// ---------------------------------------------------------------------------------------------
// Case (f) `quick_rods`: validation/cases/quick_rods_liggghts.toml (the quick rod preset with
// LIGGGHTS's law) in granalign and in LIGGGHTS from granalign's prepared start
// (validation/liggghts/quick_rods), LIGGGHTS's output read back through granalign's observer and
// steady-state code; per leg A (6), zeta, alpha, mu_eff, solid fraction within max(2%, 2
// combined standard errors, 2 sqrt2 run-to-run s.d.) over a common window, and the seed
// ensembles (6 seeds each, both from granalign's prepared starts without stretch) within max(2%,
// 2 s.e. of the difference) (scenarios/src/liggghts/shear_box.rs). Every row passes.
// ---------------------------------------------------------------------------------------------

/// Every row passes except those recorded as open differences (`shear_box::QUICK_RODS_KNOWN`,
/// none at present), which must fail (so a fix makes this test fail and the docs get updated).
fn assert_all_pass(rows: &[validate::Row]) {
    use granalign::scenarios::liggghts::shear_box::is_known_difference;
    print!("{}", validate::format_table(rows));
    assert_eq!(rows.len(), 42, "2 legs x (window + 10 quantities) for seed 1, 2 legs x 10 seed means");
    for r in rows.iter().filter(|r| !is_known_difference(&r.quantity)) {
        assert!(r.pass, "{}: {} differs by {:?} (tolerance {:e}) at {}", r.name, r.quantity, r.diff, r.tol, r.at);
    }
    let known: Vec<&validate::Row> = rows.iter().filter(|r| is_known_difference(&r.quantity)).collect();
    assert!(known.iter().all(|r| !r.pass), "a recorded difference now passes: update shear_box::QUICK_RODS_KNOWN and docs/validation.md");
}

#[test]
fn quick_rods_committed_runs_agree() {
    let val = validate::validation_dir().unwrap();
    assert_all_pass(&granalign::scenarios::liggghts::shear_box::case_f_rows(&val, false, false).unwrap());
}

/// granalign's side re-run (about 2.5 minutes on 2 cores), against the committed LIGGGHTS statistics.
#[test]
fn quick_rods_granalign_rerun_agrees() {
    let val = validate::validation_dir().unwrap();
    assert_all_pass(&granalign::scenarios::liggghts::shear_box::case_f_rows(&val, true, false).unwrap());
}

#[test]
fn quick_rods_comparison_can_fail() {
    use granalign::scenarios::liggghts::shear_box::quick_rods_rows;
    use granalign::scenarios::observe_shear::read_timeseries;
    let val = validate::validation_dir().unwrap();
    let scene = granalign::scenarios::scene::Scene::from_file(&val.join("cases/quick_rods_liggghts.toml")).unwrap();
    let d = val.join("liggghts/quick_rods");
    let g = read_timeseries(&std::fs::read_to_string(d.join("granalign_timeseries.csv")).unwrap()).unwrap();
    let l = read_timeseries(&std::fs::read_to_string(d.join("liggghts_timeseries.csv")).unwrap()).unwrap();
    let spread: granalign::scenarios::liggghts::shear_box::SeedSpread = serde_json::from_str(&std::fs::read_to_string(d.join("seeds.json")).unwrap()).unwrap();
    // mu_eff 15% higher in LIGGGHTS: above 2 sqrt2 run-to-run s.d. (0.05 of 0.54) and 2 s.e.
    let mut l2 = l.clone();
    l2.iter_mut().for_each(|r| r.mu_eff *= 1.15);
    let rows = quick_rods_rows(&scene, &g, &l2, &spread).unwrap();
    assert!(rows.iter().any(|r| r.quantity.ends_with("mu_eff") && !r.pass), "a 15% mu_eff shift is not detected");
    // solid fraction 5% higher (0.027 against a tolerance of 0.021)
    let mut l3 = l.clone();
    l3.iter_mut().for_each(|r| r.solid_fraction *= 1.05);
    let rows = quick_rods_rows(&scene, &g, &l3, &spread).unwrap();
    assert!(rows.iter().any(|r| r.quantity.ends_with("solid_fraction") && !r.pass), "a 5% solid fraction shift is not detected");
    // the unmodified data pass these rows
    let rows = quick_rods_rows(&scene, &g, &l, &spread).unwrap();
    assert!(rows.iter().filter(|r| r.quantity.ends_with("mu_eff") || r.quantity.ends_with("solid_fraction")).all(|r| r.pass));
}

#[test]
fn quick_rods_deck_is_the_committed_one() {
    use granalign::scenarios::liggghts::shear_box::{quick_rods_legs, QUICK_RODS_LEG_STEPS, QUICK_RODS_OUTPUT, QUICK_RODS_TITLE};
    let val = validate::validation_dir().unwrap();
    let scene = granalign::scenarios::scene::Scene::from_file(&val.join("cases/quick_rods_liggghts.toml")).unwrap();
    let d = val.join("liggghts/quick_rods");
    let state: BoxState = serde_json::from_str(&std::fs::read_to_string(d.join("state.json")).unwrap()).unwrap();
    let (deck, tpl) = deck_text(&state, &quick_rods_legs(&scene, QUICK_RODS_LEG_STEPS), &QUICK_RODS_OUTPUT, QUICK_RODS_TITLE).unwrap();
    assert_eq!(deck, std::fs::read_to_string(d.join("in.deck")).unwrap());
    assert_eq!(tpl, std::fs::read_to_string(d.join("rod.multisphere")).unwrap());
}

/// The LIGGGHTS comparison's prepared start checks its scene as a granalign shear run does
/// (it skipped `Scene::shear_checked`, so a field that does not apply passed there).
#[test]
fn prepared_start_refuses_what_a_shear_run_refuses() {
    use granalign::scenarios::liggghts::shear_box::prepared_start;
    let val = validate::validation_dir().unwrap();
    let text = std::fs::read_to_string(val.join("cases/quick_rods_liggghts.toml")).unwrap();
    let scene = granalign::scenarios::scene::Scene::from_toml(&format!("{text}\n[output]\nevery = 10\n")).unwrap();
    let e = prepared_start(&scene).err().expect("output.every refused").to_string();
    assert!(e.contains("output.every") && e.contains("apply to a [shear] scene"), "{e}");
}

/// A missing reference file of case (f) names the file (it said only "No such file or directory").
#[test]
fn quick_rods_missing_reference_files_are_named() {
    let val = validate::validation_dir().unwrap();
    let copy = std::env::temp_dir().join(format!("granalign-val-missing-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&copy);
    std::fs::create_dir_all(copy.join("liggghts/quick_rods")).unwrap();
    std::fs::create_dir_all(copy.join("cases")).unwrap();
    std::fs::copy(val.join("cases/quick_rods_liggghts.toml"), copy.join("cases/quick_rods_liggghts.toml")).unwrap();
    let d = val.join("liggghts/quick_rods");
    // Each file of the committed case missing in turn.
    for missing in ["state.json", "log.liggghts", "liggghts_timeseries.csv", "granalign_timeseries.csv", "seeds.json"] {
        for f in ["state.json", "log.liggghts", "liggghts_timeseries.csv", "granalign_timeseries.csv", "seeds.json"] {
            let to = copy.join("liggghts/quick_rods").join(f);
            let _ = std::fs::remove_file(&to);
            if f != missing {
                std::fs::copy(d.join(f), &to).unwrap();
            }
        }
        let e = granalign::scenarios::liggghts::shear_box::case_f_rows(&copy, false, false).err().unwrap_or_else(|| panic!("{missing} missing: no error"));
        let path = copy.join("liggghts/quick_rods").join(missing).display().to_string();
        assert!(e.contains(&path), "{missing} missing: {e}");
    }
    let _ = std::fs::remove_dir_all(&copy);
}
