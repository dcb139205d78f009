//! The LIGGGHTS dump/log reader against the committed reference cases in validation/liggghts/.
#![allow(clippy::excessive_precision)] // literals are copied verbatim from the %.17g dumps

use granalign_scenarios::liggghts::dump::{
    find_step, read_dump_custom, read_dump_file, read_thermo_log, DumpError,
};
use std::path::PathBuf;

fn case(name: &str, file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("validation/liggghts")
        .join(name)
        .join(file)
}

fn text(name: &str, file: &str) -> String {
    std::fs::read_to_string(case(name, file)).expect("reference file present")
}

const ATOM_COLUMNS: [&str; 19] = [
    "id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius", "mass",
    "fx", "fy", "fz", "tqx", "tqy", "tqz",
];

#[test]
fn head_on_every10_frames_and_exact_values() {
    let frames = read_dump_file(&case("head_on", "dump.every10.liggghts")).unwrap();
    assert_eq!(frames.len(), 101);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.step, 10 * k as u64);
        assert_eq!(f.len(), 2);
        assert_eq!(f.columns, ATOM_COLUMNS);
        assert_eq!(f.box_bounds, [[-0.01, 0.01]; 3]);
    }
    let f0 = &frames[0];
    // written as -0.00080000000000000004 / 0.00075000000000000002 / 4.4178646691106464e-06
    assert_eq!(f0.value(1, "x"), Some(-8.0e-4));
    assert_eq!(f0.value(2, "x"), Some(8.0e-4));
    assert_eq!(f0.value(1, "vx"), Some(0.25));
    assert_eq!(f0.value(2, "vx"), Some(-0.25));
    assert_eq!(f0.column("radius").unwrap(), vec![7.5e-4, 7.5e-4]);
    assert_eq!(f0.value(1, "mass"), Some(4.4178646691106464e-06));
    let last = find_step(&frames, 1000).unwrap();
    assert_eq!(last.value(2, "x"), Some(0.00086798044983651794));
    assert_eq!(last.value(2, "vx"), Some(0.20503107256618594));
    assert_eq!(last.value(1, "vx"), Some(-0.20503107256618594));
    // bit-level: each token of a row parses to the same bits the reader returns
    let raw = text("head_on", "dump.every10.liggghts");
    let row_line = raw.lines().nth(9).unwrap(); // first atom row of frame 0
    let toks: Vec<f64> = row_line
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(toks.len(), 19);
    let id = toks[0] as u64;
    for (k, name) in ATOM_COLUMNS.iter().enumerate() {
        assert_eq!(
            f0.value(id, name).unwrap().to_bits(),
            toks[k].to_bits(),
            "{name}"
        );
    }
}

#[test]
fn every_step_dump_and_pair_local() {
    let frames = read_dump_file(&case("oblique_slide", "dump.every1.liggghts")).unwrap();
    assert_eq!(frames.len(), 1001);
    assert!(frames.iter().enumerate().all(|(k, f)| f.step == k as u64));
    assert_eq!(frames[0].value(2, "omegay"), Some(-1000.0));
    assert_eq!(frames[0].value(2, "z"), Some(1.6e-3));

    let local = read_dump_file(&case("head_on", "dump.pairlocal.liggghts")).unwrap();
    assert_eq!(local.len(), 1001);
    let touching: Vec<u64> = local
        .iter()
        .filter(|f| !f.is_empty())
        .map(|f| f.step)
        .collect();
    assert_eq!(touching.len(), 225);
    assert_eq!((touching[0], *touching.last().unwrap()), (200, 424));
    let f = find_step(&local, 300).unwrap();
    assert_eq!(f.columns.len(), 13);
    assert_eq!(f.columns[0], "c_pl[1]");
    assert_eq!(f.column("c_pl[1]").unwrap(), vec![1.0]);
    assert_eq!(f.column("c_pl[2]").unwrap(), vec![2.0]);
    assert!(f.by_id().is_none()); // no `id` column in a dump local frame
}

#[test]
fn sphere_wall_sorted_by_id() {
    let frames = read_dump_file(&case("sphere_wall", "dump.every10.liggghts")).unwrap();
    assert_eq!(frames.len(), 101);
    let f = find_step(&frames, 600).unwrap();
    let rows = f.by_id().unwrap();
    let ids: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(ids, (1..=10).map(f64::from).collect::<Vec<_>>());
    assert_eq!(f.value(10, "omegax"), Some(-102.88348444590827));
    // wall sphere 5 moves with fix move linear 0.1 0 0: x = x0 + v * (step * dt), written as
    // 5.9999999999999995e-05, which is 0.1 * (600 * 1e-6) and not the double nearest 6e-5
    assert_eq!(f.value(5, "x"), Some(0.1 * (600.0 * 1e-6)));
    assert_ne!(f.value(5, "x"), Some(6e-05));
    assert_eq!(f.value(5, "vx"), Some(0.1));
}

#[test]
fn two_rods_body_dump() {
    let bodies = read_dump_file(&case("two_rods", "dump.bodies.every10.liggghts")).unwrap();
    assert_eq!(bodies.len(), 301);
    assert_eq!(bodies.last().unwrap().step, 3000);
    let b0 = &bodies[0];
    assert_eq!(b0.len(), 2);
    assert_eq!(b0.columns.len(), 27);
    assert_eq!(b0.column("c_bm").unwrap(), vec![2.2641556429192065e-05; 2]);
    let k = |n: &str| b0.column_index(n).unwrap();
    let rod2 = b0.rows.iter().find(|r| r[k("c_bid")] == 2.0).unwrap();
    assert_eq!(
        [rod2[k("c_bx[1]")], rod2[k("c_bx[2]")], rod2[k("c_bx[3]")]],
        [2.0e-3, 5.0e-4, 1.7e-3]
    );
    assert_eq!(rod2[k("c_bv[3]")], -0.2);
    assert_eq!(rod2[k("c_bI[2]")], 5.7233781934005705e-12);
    assert_eq!(
        [
            rod2[k("c_bq[1]")],
            rod2[k("c_bq[2]")],
            rod2[k("c_bq[3]")],
            rod2[k("c_bq[4]")]
        ],
        [1.0, 0.0, 0.0, 0.0]
    );

    let atoms = read_dump_file(&case("two_rods", "dump.every10.liggghts")).unwrap();
    assert_eq!(atoms.len(), 301);
    assert!(atoms.iter().all(|f| f.len() == 14));
    assert_eq!(atoms[0].value(14, "y"), Some(2.75e-3)); // sphere 14: rod 2 COM y + 3 * 7.5e-4
                                                        // sphere 8: 5e-4 + (-2.25e-3) rounds to -0.0017499999999999998, not to -1.75e-3
    assert_eq!(atoms[0].value(8, "y"), Some(5.0e-4 + (-2.25e-3)));
}

#[test]
fn thermo_logs() {
    let blocks = read_thermo_log(&text("head_on", "log.liggghts")).unwrap();
    assert_eq!(blocks.len(), 1);
    assert_eq!(blocks[0].columns, vec!["Step", "Atoms", "KinEng"]);
    let steps = blocks[0].column("Step").unwrap();
    assert_eq!(
        steps,
        (0..=10).map(|k| 100.0 * k as f64).collect::<Vec<_>>()
    );
    assert_eq!(blocks[0].column("KinEng").unwrap()[0], 2.7611654e-07);
    assert_eq!(blocks[0].column("KinEng").unwrap()[10], 1.8571705e-07);

    // two runs: the insertion run (INFO lines interleaved) and the 3000-step run
    let blocks = read_thermo_log(&text("two_rods", "log.liggghts")).unwrap();
    assert_eq!(blocks.len(), 2);
    assert_eq!(blocks[0].column("Atoms").unwrap(), vec![0.0, 14.0]);
    assert_eq!(blocks[1].rows.len(), 31);
    assert_eq!(blocks[1].column("Step").unwrap()[30], 3000.0);

    // truncated log: no Loop time line
    let log = text("head_on", "log.liggghts");
    let cut = &log[..log.find("Loop time").unwrap()];
    let err = read_thermo_log(cut).unwrap_err();
    assert!(err.line().is_some());
    // a bad number in a row names its line
    let bad = log.replacen("1.8571705e-07", "1.85x", 1);
    let line = bad.lines().position(|l| l.contains("1.85x")).unwrap() + 1;
    assert_eq!(read_thermo_log(&bad).unwrap_err().line(), Some(line));
}

#[test]
fn malformed_dumps_are_errors_with_line_numbers() {
    let raw = text("head_on", "dump.every10.liggghts");
    let lines: Vec<&str> = raw.lines().collect();
    // frame = 11 lines (9 header + 2 rows); cut the 3rd frame after its first row
    let truncated = lines[..(2 * 11 + 10)].join("\n");
    let err = read_dump_custom(&truncated).unwrap_err();
    assert_eq!(err.line(), Some(2 * 11 + 11), "{err}");
    assert!(err.to_string().contains("truncated"), "{err}");

    // a frame whose rows stop early, followed by the next frame
    let mut dropped = lines.clone();
    dropped.remove(2 * 11 + 10); // second row of frame 3
    let err = read_dump_custom(&dropped.join("\n")).unwrap_err();
    assert_eq!(err.line(), Some(2 * 11 + 11), "{err}");

    // a non-number
    let mut bad = lines.clone();
    let replaced = bad[9].replacen("0.25", "0.2S", 1);
    bad[9] = &replaced;
    let err = read_dump_custom(&bad.join("\n")).unwrap_err();
    assert_eq!(err.line(), Some(10), "{err}");
    assert!(err.to_string().contains("0.2S"), "{err}");

    // wrong number of values in a row
    let mut short = lines.clone();
    let cut_row = short[9]
        .rsplit_once(' ')
        .unwrap()
        .0
        .trim_end()
        .rsplit_once(' ')
        .unwrap()
        .0
        .to_string();
    short[9] = &cut_row;
    assert_eq!(
        read_dump_custom(&short.join("\n")).unwrap_err().line(),
        Some(10)
    );

    // garbage time step, garbage count, not a dump
    assert_eq!(
        read_dump_custom("ITEM: TIMESTEP\nten\n")
            .unwrap_err()
            .line(),
        Some(2)
    );
    assert_eq!(
        read_dump_custom("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n-1\n")
            .unwrap_err()
            .line(),
        Some(4)
    );
    assert_eq!(
        read_dump_custom("LAMMPS data file\n").unwrap_err().line(),
        Some(1)
    );

    // missing file
    let err = read_dump_file(&case("head_on", "no_such_dump")).unwrap_err();
    assert!(matches!(err, DumpError::Io { .. }));
}

/// A frame's count past what the file holds is an error at the line after the last one that
/// names the count's line and what the file has (it sized an allocation: 1e17 aborted).
#[test]
fn a_count_past_the_file_is_an_error_not_an_abort() {
    let raw = text("head_on", "dump.every10.liggghts");
    let lines: Vec<&str> = raw.lines().collect();
    let mut huge = lines.clone();
    huge[3] = "99999999999999999";
    let err = read_dump_custom(&huge.join("\n")).unwrap_err();
    assert_eq!(err.line(), Some(lines.len() + 1), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("line 4 announces 99999999999999999 rows") && msg.contains(&format!("the file has only {} more lines", lines.len() - 9)), "{msg}");
    // usize::MAX and one past it (not a count)
    huge[3] = "18446744073709551615";
    assert_eq!(read_dump_custom(&huge.join("\n")).unwrap_err().line(), Some(lines.len() + 1));
    huge[3] = "18446744073709551616";
    assert_eq!(read_dump_custom(&huge.join("\n")).unwrap_err().line(), Some(4));
}

/// Ids are integers from 1 to 2^53, read strictly: 1e20 became u64::MAX, -1 became 0 and 1.5
/// became 1 when the f64 was cast.
#[test]
fn ids_are_strict_integers_with_the_line() {
    let raw = text("head_on", "dump.every10.liggghts");
    let lines: Vec<&str> = raw.lines().collect();
    assert!(lines[9].starts_with("1 1 "), "{}", lines[9]);
    for bad in ["99999999999999999999", "-1", "0", "1.5", "1e0", "+1", "9007199254740993", "nan"] {
        let mut l = lines.clone();
        let row = format!("{bad}{}", &lines[9][1..]);
        l[9] = &row;
        let err = read_dump_custom(&l.join("\n")).unwrap_err();
        assert_eq!(err.line(), Some(10), "{bad}: {err}");
        assert!(err.to_string().contains("id") && err.to_string().contains(&format!("{bad:?}")), "{bad}: {err}");
    }
    // the largest id passes and is exact
    let mut l = lines.clone();
    let row = format!("9007199254740992{}", &lines[9][1..]);
    l[9] = &row;
    let f = read_dump_custom(&l.join("\n")).unwrap();
    assert!(f[0].row_by_id(1 << 53).is_some());
    // body ids of a dump local (c_bid)
    let raw = text("two_rods", "dump.bodies.every10.liggghts");
    let bad = raw.replacen("\n2 2.2641556429192065e-05", "\n2.5 2.2641556429192065e-05", 1);
    let line = bad.lines().position(|l| l.starts_with("2.5 ")).unwrap() + 1;
    let err = read_dump_custom(&bad).unwrap_err();
    assert_eq!(err.line(), Some(line), "{err}");
    assert!(err.to_string().contains("c_bid"), "{err}");
}
