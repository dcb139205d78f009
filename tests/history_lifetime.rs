//! How long a contact's tangential stretch lives (docs/validation.md, difference 11).
//!
//! granalign's own part (`rotate`) and `project-reset` zero the stretch the moment two spheres
//! part, so every new contact starts unstretched. LIGGGHTS 3.8.0's `tangential history`
//! (`project`) keeps it while the pair stays in the neighbour list and drops it at the next list
//! rebuild if the spheres are apart there; case (e) of the validation agrees over 4000 steps only
//! with this rule. One sphere slides (prescribed velocity v_t along x) over a heavy free one,
//! parts by 1e-5 m (less than skin/2, so no rebuild), and touches again.
use granalign::engine::contact::{LawSpec, PaperHertz, StiffnessSpec, TangentialSpec};
use granalign::engine::domain::Domain;
use granalign::engine::glam::DVec3;
use granalign::engine::integrate::RotationScheme;
use granalign::engine::state::Motion;
use granalign::engine::Simulation;

const R: f64 = 7.5e-4;
const DT: f64 = 1e-6;
const VT: f64 = 0.05;
const SKIN: f64 = 1e-4;
/// Overlap while touching (m): the Coulomb cap mu (k_n/k_t) delta = 5e-6 m of stretch is far
/// above the 10 v_t dt = 5e-7 m built up below, so the stretch is never capped here.
const OVERLAP: f64 = 1e-5;

struct Scene {
    sim: Simulation,
    slider: usize,
    far: usize,
}

fn scene(tangential: TangentialSpec) -> Scene {
    scene_at(tangential, -OVERLAP, false)
}

/// The scene with the slider's gap to the base sphere `gap` (m; negative: overlapping), and with
/// `crowd` 576 more spheres at rest, apart from each other and from the rest, below them (enough
/// for `Simulation::run` to step on a team).
fn scene_at(tangential: TangentialSpec, gap: f64, crowd: bool) -> Scene {
    let law = LawSpec { stiffness: StiffnessSpec::Paper(PaperHertz { kn: 81e3, kt: 86e3, gamma_n: 0.0, gamma_t: 0.0 }), tangential, mu: 0.5, clip_tensile: true };
    let mut sim = Simulation::new(Domain::new(DVec3::splat(-0.01), DVec3::splat(0.01), [false; 3]), law, RotationScheme::NoSquish, SKIN);
    // A base sphere so heavy that the contact does not move it measurably.
    sim.add_sphere(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, R, 1e12, Motion::Free);
    let slider = sim.add_sphere(DVec3::new(0.0, 0.0, 2.0 * R + gap), DVec3::new(VT, 0.0, 0.0), DVec3::ZERO, R, 2500.0, Motion::Prescribed);
    // A free sphere far away: moving it by more than skin/2 forces a list rebuild.
    let far = sim.add_sphere(DVec3::new(5e-3, 5e-3, 5e-3), DVec3::ZERO, DVec3::ZERO, R, 2500.0, Motion::Free);
    if crowd {
        for k in 0..12 * 12 * 4 {
            let c = DVec3::new((k % 12) as f64, ((k / 12) % 12) as f64, (k / 144) as f64);
            sim.add_sphere(DVec3::splat(-9.5e-3) + 2.2 * R * c, DVec3::ZERO, DVec3::ZERO, R, 2500.0, Motion::Free);
        }
    }
    sim.dt = DT;
    sim.setup().unwrap();
    Scene { sim, slider, far }
}

impl Scene {
    fn stretch(&self) -> f64 {
        let p = (0..self.sim.list.len()).find(|&p| self.sim.list.pair(p) == (self.slider as u32, 0));
        p.map_or(0.0, |p| self.sim.list.xi[p].length())
    }
    fn lift(&mut self, dz: f64) {
        self.sim.spheres.x[self.slider].z += dz;
    }
    fn steps(&mut self, n: usize) {
        for _ in 0..n {
            self.sim.step().unwrap();
        }
    }
    /// Slide 10 steps, part for one step (optionally forcing a rebuild then), touch again for one.
    /// Returns the stretch before parting and after touching again (m).
    fn slide_part_touch(&mut self, rebuild_while_apart: bool) -> (f64, f64) {
        self.steps(10);
        let before = self.stretch();
        self.lift(2.0 * OVERLAP);
        let builds = self.sim.list.builds;
        if rebuild_while_apart {
            self.sim.spheres.x[self.far].x += SKIN;
        }
        self.steps(1);
        assert_eq!(self.sim.list.builds > builds, rebuild_while_apart, "rebuild only when forced");
        let builds = self.sim.list.builds;
        self.lift(-2.0 * OVERLAP);
        self.steps(1);
        assert_eq!(self.sim.list.builds, builds, "no rebuild when touching again");
        (before, self.stretch())
    }
}

const FRESH: f64 = VT * DT;

/// Within 1e-6: the slider has moved 6e-7 m along x by then, which tilts e_n by 4e-4 rad and
/// shortens the tangential velocity by 1 - cos(4e-4) = 8e-8 of itself.
fn assert_fresh(got: f64, what: &str) {
    assert!((got - FRESH).abs() < 1e-6 * FRESH, "{what}: stretch {got:e} m after touching again, expected a fresh v_t dt = {FRESH:e} m");
}

#[test]
fn liggghts_part_keeps_the_stretch_until_a_rebuild_while_apart() {
    let mut s = scene(TangentialSpec::Project);
    let (before, after) = s.slide_part_touch(false);
    assert!((before - 10.0 * FRESH).abs() < 1e-6 * before, "10 sliding steps build 10 v_t dt, got {before:e}");
    // Kept while apart, then one more v_t dt.
    assert!((after - (before + FRESH)).abs() < 1e-6 * after, "project: expected {:e} after touching again, got {after:e}", before + FRESH);
    // Parted at a rebuild: the stretch is dropped there.
    let mut s = scene(TangentialSpec::Project);
    let (before, after) = s.slide_part_touch(true);
    assert!(before > 9.0 * FRESH);
    assert_fresh(after, "project, rebuilt while apart");
}

#[test]
fn granalign_parts_reset_the_stretch_at_separation() {
    for t in [TangentialSpec::Rotate, TangentialSpec::ProjectReset] {
        for rebuild in [false, true] {
            let mut s = scene(t);
            let (before, after) = s.slide_part_touch(rebuild);
            assert!(before > 9.0 * FRESH, "{t:?}: the stretch did not build up ({before:e})");
            assert_fresh(after, &format!("{t:?}, rebuild while apart: {rebuild}"));
        }
    }
}

/// The slider's gap at the build in the asleep-pair tests (m): listed (under the skin), asleep
/// while every sphere has moved less than GAP/2 since.
const GAP: f64 = 2e-5;

/// A pair asleep at the build (gap g_0 = 2e-5 m, so asleep while every sphere has moved less
/// than g_0/2 since: engine/src/neighbor.rs) is woken by the slider's move into contact, slides
/// for 10 steps, is moved back to where it was at the build (the largest displacement since the
/// build now only the 5e-7 m slid along x, far under g_0/2) and parts there for one step, then
/// touches again. The level that wakes pairs must not fall back between builds: if it did, the
/// pair would sleep through the step it parted in, keep the stretch granalign's parts reset at
/// separation, and resume with it.
#[test]
fn a_pair_that_parts_where_it_slept_resets_its_stretch() {
    for t in [TangentialSpec::Rotate, TangentialSpec::ProjectReset] {
        let mut s = scene_at(t, GAP, false);
        let builds = s.sim.list.builds;
        let p = (0..s.sim.list.len()).find(|&p| s.sim.list.pair(p) == (s.slider as u32, 0)).expect("the slider's pair is listed");
        let wake = s.sim.list.partners[p].wake;
        assert!(wake > 0, "{t:?}: the pair is asleep at the build (byte {wake})");
        s.lift(-(GAP + OVERLAP));
        s.steps(10);
        let before = s.stretch();
        assert!(before > 9.0 * FRESH, "{t:?}: the stretch did not build up ({before:e})");
        s.lift(GAP + OVERLAP);
        let d2 = s.sim.spheres.x.iter().zip(s.sim.list.reference_positions()).map(|(a, b)| (*a - *b).length_squared()).fold(0.0, f64::max);
        assert!(wake > s.sim.list.level_of(d2), "{t:?}: the scene must bring the displacement since the build back under the pair's gap");
        s.steps(1);
        s.lift(-(GAP + OVERLAP));
        s.steps(1);
        assert_eq!(s.sim.list.builds, builds, "{t:?}: no rebuild in between");
        assert_fresh(s.stretch(), &format!("{t:?}, parted where it slept"));
    }
}

/// The same on a team of two threads, whose steps keep their own level
/// (`Simulation::team_steps`): 10 steps sliding, 8 parted where the pair slept, 8 touching.
#[test]
fn a_team_run_keeps_the_level_between_builds_too() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    for t in [TangentialSpec::Rotate, TangentialSpec::ProjectReset] {
        let mut s = scene_at(t, GAP, true);
        s.sim.parallel_min_spheres = 0;
        let builds = s.sim.list.builds;
        pool.install(|| {
            s.lift(-(GAP + OVERLAP));
            s.sim.run(10).unwrap();
            s.lift(GAP + OVERLAP);
            s.sim.run(8).unwrap();
            s.lift(-(GAP + OVERLAP));
            s.sim.run(8).unwrap();
        });
        assert_eq!(s.sim.list.builds, builds, "{t:?}: no rebuild in between");
        let got = s.stretch();
        // The slider has slid 1.3e-6 m by then: e_n tilts by 9e-4 rad, 4e-7 of the stretch.
        assert!((got - 8.0 * FRESH).abs() < 1e-6 * 8.0 * FRESH, "{t:?}: stretch {got:e} m after 8 steps touching again, expected a fresh 8 v_t dt = {:e} m", 8.0 * FRESH);
    }
}
