//! The contact stress sigma_ab = (1/V) sum F_a d_b is fed back into the box size by the shear
//! cell's preparation, so its round-off decides the realisation of every shear run. It must not
//! depend on the order in which the force kernel happens to record the contacts (the neighbour
//! list's storage order, the team's split): `observe::contact_stress` sums them by (lower
//! sphere, higher sphere).
use granalign::engine::integrate::RotationScheme;
use granalign::engine::observe;
use granalign::scenarios::shear::GrainOrder;
mod common;

fn bits(s: [[f64; 3]; 3]) -> Vec<u64> {
    s.iter().flatten().map(|x| x.to_bits()).collect()
}

#[test]
fn contact_stress_does_not_depend_on_the_order_of_the_records() {
    let mut sim = common::sheared_quick_cell(123, RotationScheme::NoSquish, GrainOrder::Lattice);
    sim.record_every = 1;
    sim.step().unwrap();
    let n = sim.contacts.iter().count();
    assert!(n > 200, "only {n} recorded contacts: too few for the order of a sum to show");
    let forward = observe::contact_stress(&sim);
    assert!(forward[2][2] > 0.0, "a compressed packing has a compressive sigma_zz: {forward:?}");
    // A plain sum of the same products in list order and in reverse order: these contacts are
    // enough for the order to change its round-off (else this test could not fail).
    let l = sim.domain.length();
    let plain = |contacts: &mut dyn Iterator<Item = &granalign::engine::contact::Contact>| {
        let mut s = 0.0f64;
        for c in contacts {
            let (i, j) = sim.list.pair(c.pair as usize);
            let sh = sim.list.partners[c.pair as usize].shift;
            let d = sim.spheres.x[i as usize] - sim.spheres.x[j as usize] - glam::DVec3::new(sh[0] as f64, sh[1] as f64, sh[2] as f64) * l;
            s += c.f.x * d.z + c.f.y * d.x + c.f.z * d.y;
        }
        s
    };
    let listed: Vec<_> = sim.contacts.iter().cloned().collect();
    let (a, b) = (plain(&mut listed.iter()), plain(&mut listed.iter().rev()));
    assert_ne!(a.to_bits(), b.to_bits(), "the plain sums in both orders agree to the bit ({a}): the test below could not fail");
    // The same contacts recorded the other way round.
    sim.contacts.parts.reverse();
    for p in &mut sim.contacts.parts {
        p.reverse();
    }
    let backward = observe::contact_stress(&sim);
    assert_eq!(bits(forward), bits(backward), "contact stress {forward:?} from the list's order, {backward:?} from the reverse");
}
