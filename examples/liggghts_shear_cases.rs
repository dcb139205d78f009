//! Writes the initial states and LIGGGHTS decks of the shear-box validation cases (issue 5, (e)
//! and (f)); see validation/liggghts/shear_box/case.md and quick_rods/case.md.
//!
//!     cargo run --release --example liggghts_shear_cases -- e DIR
use granalign::scenarios::liggghts::shear_box::{deck_text, BoxState, DeckOutput, Leg};
use granalign::scenarios::scene::Scene;
use granalign::scenarios::shear::{add_walls, prepare};
use granalign_engine::integrate::RotationScheme;
use granalign_engine::shape::ClumpTemplate;
use std::path::PathBuf;
use granalign_engine::glam::DVec3;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).expect("case: e").as_str();
    let dir = PathBuf::from(args.get(2).expect("output dir"));
    std::fs::create_dir_all(&dir).unwrap();
    let val = granalign::scenarios::validate::validation_dir().unwrap();
    let scene = Scene::from_file(&val.join("cases/quick_rods_liggghts.toml")).unwrap();
    let law = scene.law().unwrap();
    let rho = scene.material.density;
    match which {
        "e" => {
            let mut spec = scene.shear.clone().unwrap();
            spec.grains = 48;
            spec.seed = 7;
            let tpl = ClumpTemplate::from_shape_ratio(spec.shape_ratio, spec.sphere_diameter, rho).unwrap();
            let dt = 5e-6;
            let (mut sim, prep) = prepare(&spec, law, RotationScheme::Liggghts, scene.neighbor.skin, &tpl, dt, |_| {}).unwrap();
            eprintln!("prepared: {} steps, p = {}, phi = {}", prep.steps, prep.pressure, prep.solid_fraction);
            let (b, t) = add_walls(&mut sim, &spec, rho);
            sim.set_law(law);
            sim.run(4000).unwrap();
            sim.walls[t].vx = 0.5 * spec.velocity;
            sim.walls[b].vx = -0.5 * spec.velocity;
            sim.run(4000).unwrap();
            eprintln!("wall forces {:?} {:?}, load {}", sim.walls[b].force, sim.walls[t].force, sim.walls[t].load);
            let mut state = BoxState::from_sim(&sim, b, t, &scene.contact, rho);
            // The exact union values of validation/liggghts/two_rods/case.md (granalign's union
            // integral gives the same to 1 ulp), and the sphere offsets as exact literals.
            state.template.spheres = [-2.25e-3, -1.5e-3, -7.5e-4, 0.0, 7.5e-4, 1.5e-3, 2.25e-3].map(|x| [x, 0.0, 0.0, 7.5e-4]).to_vec();
            state.template.mass = 2.2641556429192065e-05;
            state.template.inertia = [5.7233781934005705e-12, 6.212_233_902_049_914e-11, 6.212_233_902_049_914e-11];
            std::fs::write(dir.join("state.json"), serde_json::to_string_pretty(&state).unwrap()).unwrap();
            let legs = [Leg { steps: granalign::scenarios::liggghts::shear_box::SHEAR_BOX_STEPS, vx: [state.walls[0].v[0], state.walls[1].v[0]] }];
            let (deck, tplf) = deck_text(&state, &legs, &DeckOutput { thermo_every: 1, body_every: 1, atom_every: 1, wall_avg_every: 0 }, "granalign case (e) shear_box: 48 r_g = 0.6 rods between two load-controlled sphere walls, sheared").unwrap();
            std::fs::write(dir.join("in.deck"), deck).unwrap();
            std::fs::write(dir.join("rod.multisphere"), tplf).unwrap();
            eprintln!("mass {:e} inertia {:?}", tpl.mass, tpl.principal_moments);
        }
        "e-probe" => {
            use granalign::scenarios::liggghts::shear_box::{compare_steps, BoxReference};
            let state: BoxState = serde_json::from_str(&std::fs::read_to_string(dir.join("state.json")).unwrap()).unwrap();
            let r = BoxReference::read(&dir).unwrap();
            let steps: u64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(4000);
            let c = compare_steps("shear_box", &state, &r, steps, steps, 1e-6).unwrap();
            print!("{}", granalign::scenarios::validate::format_table(&c.rows));
            println!("horizon {}", c.horizon);
            for (s, d) in &c.per_step {
                if s % 250 == 0 || *s < 5 {
                    println!("{s} {d:.3e}");
                }
            }
        }
        "f-step" => {
            // f-step DIR STEPS: case (f)'s committed start sheared for STEPS steps with every-step
            // thermo and body output, as case (e) (run LIGGGHTS in DIR, then e-probe DIR STEPS).
            let fdir = val.join("liggghts/quick_rods");
            let mut state: BoxState = serde_json::from_str(&std::fs::read_to_string(fdir.join("state.json")).unwrap()).unwrap();
            let steps: u64 = args[3].parse().unwrap();
            let v = 0.5 * scene.shear.as_ref().unwrap().velocity;
            state.walls[0].v[0] = -v;
            state.walls[1].v[0] = v;
            let legs = [Leg { steps, vx: [-v, v] }];
            let (deck, tplf) = deck_text(&state, &legs, &DeckOutput { thermo_every: 1, body_every: 1, atom_every: 0, wall_avg_every: 0 }, "case (f) start, per-step probe").unwrap();
            std::fs::write(dir.join("state.json"), serde_json::to_string_pretty(&state).unwrap()).unwrap();
            std::fs::write(dir.join("in.deck"), deck).unwrap();
            std::fs::write(dir.join("rod.multisphere"), tplf).unwrap();
        }
        "e-pairs" => {
            let state: BoxState = serde_json::from_str(&std::fs::read_to_string(dir.join("state.json")).unwrap()).unwrap();
            let mut sim = state.build().unwrap();
            sim.record_every = 1;
            let bodies: Vec<u32> = args[3].split(',').map(|s| s.parse::<u32>().unwrap() - 1).collect();
            let upto: u64 = args[4].parse().unwrap();
            while sim.step <= upto {
                if sim.step + 3 >= upto {
                    let tf = touching_forces(&sim);
                    for p in 0..sim.list.len() {
                        let (i, j) = sim.list.pair(p);
                        let (i, j) = (i as usize, j as usize);
                        let (bi, bj) = (sim.spheres.body[i], sim.spheres.body[j]);
                        if let (true, Some((delta, f))) = (bodies.contains(&bi) || bodies.contains(&bj), tf.get(&p)) {
                            println!("step {} pair atoms {} {} bodies {} {} delta {:e} f {:?} xi {:?} shift {:?}", sim.step, i + 1, j + 1, bi as i64 + 1, bj as i64 + 1, delta, f, sim.list.xi[p], sim.list.partners[p].shift);
                        }
                    }
                }
                sim.step().unwrap();
            }
        }
        "e-step" => {
            // e-step DIR STEP ATOM_I ATOM_J: body force differences at STEP and the pair's force, with
            // LIGGGHTS's implied pair force (granalign's plus the body-force difference of i's body).
            use granalign::scenarios::liggghts::shear_box::BoxReference;
            let state: BoxState = serde_json::from_str(&std::fs::read_to_string(dir.join("state.json")).unwrap()).unwrap();
            let r = BoxReference::read(&dir).unwrap();
            let mut sim = state.build().unwrap();
            sim.record_every = 1;
            let s: u64 = args[3].parse().unwrap();
            let (ai, aj): (u32, u32) = (args[4].parse::<u32>().unwrap() - 1, args[5].parse::<u32>().unwrap() - 1);
            while sim.step < s {
                sim.step().unwrap();
            }
            let fr = &r.bodies[&s];
            let c = |n: &str| fr.column_index(n).unwrap();
            let (cid, cf) = (c("c_bid"), c("c_bf[1]"));
            let mut lf = std::collections::HashMap::new();
            for row in &fr.rows {
                lf.insert(row[cid] as usize - 1, DVec3::new(row[cf], row[cf + 1], row[cf + 2]));
            }
            let l = sim.domain.length();
            let tf = touching_forces(&sim);
            for p in 0..sim.list.len() {
                let (i, j) = sim.list.pair(p);
                if (i, j) == (ai, aj) || (i, j) == (aj, ai) {
                    let (delta, f) = tf.get(&p).copied().unwrap_or((0.0, DVec3::ZERO));
                    let sh = sim.list.partners[p].shift;
                    let d = sim.spheres.x[i as usize] - sim.spheres.x[j as usize] - DVec3::new(l.x * sh[0] as f64, l.y * sh[1] as f64, 0.0);
                    let n = d.normalize();
                    let fnv = f.dot(n) * n;
                    let ft = f - fnv;
                    let bi = sim.spheres.body[i as usize] as usize;
                    let bj = sim.spheres.body[j as usize] as usize;
                    let dfi = lf[&bi] - sim.bodies.f[bi];
                    let dfj = lf[&bj] - sim.bodies.f[bj];
                    println!("pair {} {} bodies {} {} delta {:e} shift {:?}", i + 1, j + 1, bi + 1, bj + 1, delta, sh);
                    println!("granalign pair f {f:?} |fn| {:e} |ft| {:e}", fnv.length(), ft.length());
                    println!("body {} dF (L - g) {dfi:?}; body {} dF {dfj:?}", bi + 1, bj + 1);
                    let fl = f + dfi;
                    let fln = fl.dot(n) * n;
                    let flt = fl - fln;
                    println!("implied LIGGGHTS pair f {fl:?} |fn| {:e} |ft| {:e} angle(ft) {:e} rad", fln.length(), flt.length(), (ft.dot(flt) / (ft.length() * flt.length())).min(1.0).acos());
                    println!("vt dir check: xi {:?}", sim.list.xi[p]);
                }
            }
            let mut worst: Vec<(f64, usize)> = (0..sim.bodies.len()).map(|b| ((lf[&b] - sim.bodies.f[b]).length(), b)).collect();
            worst.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
            for (d, b) in worst.iter().take(4) {
                println!("body {} |dF| {d:e} |F| {:e}", b + 1, lf[b].length());
            }
        }
        "e-onsets" => {
            // New contacts (touching now, not in the previous step) in the first steps, and whether
            // their tangential force sits at the Coulomb cap.
            let state: BoxState = serde_json::from_str(&std::fs::read_to_string(dir.join("state.json")).unwrap()).unwrap();
            let mut sim = state.build().unwrap();
            sim.record_every = 1;
            let upto: u64 = args[3].parse().unwrap();
            let mut prev: std::collections::HashSet<(u32, u32)> = std::collections::HashSet::new();
            while sim.step <= upto {
                let mut now = std::collections::HashSet::new();
                let tf = touching_forces(&sim);
                for p in 0..sim.list.len() {
                    if let Some(&(delta, f)) = tf.get(&p) {
                        let (i, j) = sim.list.pair(p);
                        now.insert((i, j));
                        if sim.step > 0 && !prev.contains(&(i, j)) && sim.spheres.body[i as usize] != sim.spheres.body[j as usize] {
                            let d = sim.spheres.x[i as usize] - sim.spheres.x[j as usize];
                            let n = (d - DVec3::new(sim.domain.length().x * sim.list.partners[p].shift[0] as f64, sim.domain.length().y * sim.list.partners[p].shift[1] as f64, 0.0)).normalize();
                            let fn_ = f.dot(n);
                            let ft = (f - fn_ * n).length();
                            println!("step {} new contact {} {} delta {:.3e} |Ft|/(mu Fn) = {:.6} shift {:?}", sim.step, i + 1, j + 1, delta, ft / (0.5 * fn_.abs()), sim.list.partners[p].shift);
                        }
                    }
                }
                prev = now;
                sim.step().unwrap();
            }
        }
        "f-state" => {
            // f-state DIR [SEED]
            let mut scene = scene.clone();
            if let Some(seed) = args.get(3) {
                scene.shear.as_mut().unwrap().seed = seed.parse().unwrap();
            }
            let (state, sim) = granalign::scenarios::liggghts::shear_box::prepared_start(&scene).unwrap();
            eprintln!("prepared start at step {}: {} bodies, {} wall spheres, dt {:e}", sim.step, state.bodies.len(), state.n_wall(), state.dt);
            std::fs::write(dir.join("state.json"), serde_json::to_string_pretty(&state).unwrap()).unwrap();
        }
        "f-deck" => {
            let state: BoxState = serde_json::from_str(&std::fs::read_to_string(dir.join("state.json")).unwrap()).unwrap();
            let legs = quick_rods_legs(&scene, &args);
            let (deck, tplf) = deck_text(&state, &legs, &granalign::scenarios::liggghts::shear_box::QUICK_RODS_OUTPUT, granalign::scenarios::liggghts::shear_box::QUICK_RODS_TITLE).unwrap();
            std::fs::write(dir.join("in.deck"), deck).unwrap();
            std::fs::write(dir.join("rod.multisphere"), tplf).unwrap();
        }
        "f-process" => {
            // f-process DIR RUN_DIR N1 N2: LIGGGHTS's output in RUN_DIR through granalign's rows and legs.
            let state: BoxState = serde_json::from_str(&std::fs::read_to_string(dir.join("state.json")).unwrap()).unwrap();
            let run = PathBuf::from(&args[3]);
            let legs = quick_rods_legs(&scene, &args[1..]);
            let (rows, legs) = granalign::scenarios::liggghts::shear_box::liggghts_shear_rows(&scene, &state, &run, &legs).unwrap();
            let mut ts = Vec::new();
            use std::io::Write;
            writeln!(ts, "{}", granalign::scenarios::observe_shear::TIMESERIES_HEADER).unwrap();
            for r in &rows {
                r.write(&mut ts).unwrap();
            }
            std::fs::write(dir.join("liggghts_timeseries.csv"), ts).unwrap();
            std::fs::write(dir.join("liggghts_summary.json"), serde_json::to_string_pretty(&serde_json::json!({ "legs": legs })).unwrap()).unwrap();
            eprintln!("{} rows; legs steady: {:?}", rows.len(), legs.iter().map(|l| (l.steady, l.steady_from_strain)).collect::<Vec<_>>());
        }
        "f-seeds" => {
            // f-seeds DIR g:SEED:SUMMARY ... l:SEED:SUMMARY ...: seeds.json from the runs' summaries
            // (granalign's summary.json; LIGGGHTS's liggghts_summary.json from f-process).
            use granalign::scenarios::liggghts::shear_box::{RunSpread, SeedSpread};
            let pick = |e: &str| -> RunSpread {
                let (seeds, texts): (Vec<u64>, Vec<String>) = args[3..].iter().filter_map(|a| a.strip_prefix(e)).map(|a| {
                    let (s, p) = a.split_once(':').unwrap();
                    (s.parse::<u64>().unwrap(), std::fs::read_to_string(p).unwrap())
                }).unzip();
                RunSpread::from_summaries(&seeds, &texts).unwrap()
            };
            let spread = SeedSpread { granalign: pick("g:"), liggghts: pick("l:") };
            std::fs::write(dir.join("seeds.json"), serde_json::to_string_pretty(&spread).unwrap()).unwrap();
        }
        "f-rows" => {
            // f-rows: the committed comparison (granalign_timeseries.csv, liggghts_timeseries.csv)
            let rows = granalign::scenarios::liggghts::shear_box::case_f_rows(&val, false, false).unwrap();
            print!("{}", granalign::scenarios::validate::format_table(&rows));
        }
        "e-rows" => {
            let (rows, _) = granalign::scenarios::liggghts::shear_box::case_e_rows(&dir).unwrap();
            print!("{}", granalign::scenarios::validate::format_table(&rows));
        }
        _ => panic!("unknown case {which}"),
    }
}

/// The legs of case (f): steps of each leg (args[3], args[4]: from granalign's run of the same scene).
fn quick_rods_legs(scene: &Scene, args: &[String]) -> Vec<Leg> {
    let n1: u64 = args[3].parse().unwrap();
    let n2: u64 = args[4].parse().unwrap();
    granalign::scenarios::liggghts::shear_box::quick_rods_legs(scene, [n1, n2])
}

/// The touching pairs of the current step: pair index -> (overlap (m), force on i (N)), from the
/// recorded contacts (`record_every = 1`; empty before the first recorded step).
fn touching_forces(sim: &granalign::engine::Simulation) -> std::collections::HashMap<usize, (f64, DVec3)> {
    let mut delta = std::collections::HashMap::new();
    granalign::engine::observe::for_touching(sim, |p, _, _, d| {
        delta.insert(p, d);
    });
    sim.recorded_contacts().map(|r| r.iter().map(|c| (c.pair as usize, (delta.get(&(c.pair as usize)).copied().unwrap_or(0.0), c.f))).collect()).unwrap_or_default()
}
