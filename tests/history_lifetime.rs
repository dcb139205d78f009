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
    let law = LawSpec { stiffness: StiffnessSpec::Paper(PaperHertz { kn: 81e3, kt: 86e3, gamma_n: 0.0, gamma_t: 0.0 }), tangential, mu: 0.5, clip_tensile: true };
    let mut sim = Simulation::new(Domain::new(DVec3::splat(-0.01), DVec3::splat(0.01), [false; 3]), law, RotationScheme::NoSquish, SKIN);
    // A base sphere so heavy that the contact does not move it measurably.
    sim.add_sphere(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, R, 1e12, Motion::Free);
    let slider = sim.add_sphere(DVec3::new(0.0, 0.0, 2.0 * R - OVERLAP), DVec3::new(VT, 0.0, 0.0), DVec3::ZERO, R, 2500.0, Motion::Prescribed);
    // A free sphere far away: moving it by more than skin/2 forces a list rebuild.
    let far = sim.add_sphere(DVec3::new(5e-3, 5e-3, 5e-3), DVec3::ZERO, DVec3::ZERO, R, 2500.0, Motion::Free);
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
