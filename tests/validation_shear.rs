//! Issue 5, case (e) `shear_box`: 48 r_g = 0.6 rods (7 spheres, exact union mass and inertia)
//! between two load-controlled sphere walls in a periodic x-y cell, sheared at V = 0.4 m/s under
//! P = 900 Pa with LIGGGHTS's `model hertz tangential history`, from the same committed state
//! in both engines (validation/liggghts/shear_box: state.json, in.deck, LIGGGHTS 3.8.0 outputs).
//! The comparison is `granalign validate`'s (scenarios/src/liggghts/shear_box.rs):
//! * every compared value within `validate::TOLERANCE` = 1e-6 of its scale at every step up to
//!   the agreement horizon `SHEAR_BOX_HORIZON` = 17, which the test requires (measured 17: steps
//!   0..17 agree to 1.5e-13, then the first new contact that starts at the Coulomb cap differs,
//!   docs/validation.md);
//! * LIGGGHTS's walls stay rigid (every wall sphere the same v_z and z shift, to 1e-12);
//! * mean wall normal and shear stress, mu_eff and mean kinetic energy over the 4000 steps
//!   within 2 combined standard errors of 8 block means (95% for independent runs).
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
        assert!(r.pass, "shear_box: {} differs by {:e} (tolerance {:e}) at {}", r.quantity, r.diff, r.tol, r.at);
    }
    assert!(cmp.horizon >= SHEAR_BOX_HORIZON, "horizon {} below {SHEAR_BOX_HORIZON}", cmp.horizon);
    // The comparison can fail: by the end the two trajectories differ by far more than 1e-6
    // (chaos amplifies the step-18 difference), so the horizon is finite.
    assert!(cmp.horizon < SHEAR_BOX_STEPS, "no divergence found: the per-step comparison is not looking");
}

#[test]
fn shear_box_negative_controls_fail() {
    let d = dir();
    let reference = BoxReference::read(&d).unwrap();
    let base: BoxState = serde_json::from_str(&std::fs::read_to_string(d.join("state.json")).unwrap()).unwrap();
    let fails = |s: &BoxState, what: &str| {
        let c = compare_steps("shear_box", s, &reference, SHEAR_BOX_HORIZON, SHEAR_BOX_HORIZON, validate::TOLERANCE).unwrap();
        assert!(c.rows.iter().any(|r| !r.pass), "{what} not detected within {SHEAR_BOX_HORIZON} steps");
    };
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
    let (deck, tpl) = deck_text(&state, &legs, &DeckOutput { thermo_every: 1, body_every: 1, atom_every: 1 }, "granalign case (e) shear_box: 48 r_g = 0.6 rods between two load-controlled sphere walls, sheared").unwrap();
    assert_eq!(deck, std::fs::read_to_string(d.join("in.deck")).unwrap());
    assert_eq!(tpl, std::fs::read_to_string(d.join("rod.multisphere")).unwrap());
    for key in ["fix             ms all multisphere allow_group_and_set yes", "move linear -2e-1 0e0 NULL", "aveforce NULL NULL", "neigh_modify    exclude group walls walls", "thermo_modify   norm no format float %.17g"] {
        assert!(deck.contains(key), "deck lacks {key}");
    }
}
