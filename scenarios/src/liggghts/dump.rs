//! Reader for LIGGGHTS `dump custom` files (and `dump local` files), and for the thermo
//! tables of `log.liggghts`.
//!
//! Values are parsed with Rust's correctly rounded `f64` parser, so a double written by
//! LIGGGHTS with `%.17g` (see `validation/liggghts/*/in.deck`) comes back bit for bit.
//! Integer columns (`id`, `type`, `%d`) are stored as `f64` too (exact below 2^53); the id
//! columns ([`ID_COLUMNS`]) must hold integers from 1 to 2^53.
//!
//! Malformed input never panics: every failure is a [`DumpError`] naming the 1-based line
//! number and what is wrong.

use std::fmt;
use std::path::Path;

/// One `ITEM: TIMESTEP` block of a dump file: a `dump custom` frame (`ITEM: ATOMS ...`)
/// or a `dump local` frame (`ITEM: ENTRIES ...`).
#[derive(Debug, Clone, PartialEq)]
pub struct DumpFrame {
    /// The time step written after `ITEM: TIMESTEP`.
    pub step: u64,
    /// Column names from the `ITEM: ATOMS` / `ITEM: ENTRIES` header, e.g. `id`, `x`, `c_pl[3]`.
    pub columns: Vec<String>,
    /// One row per atom (or local entry), in file order, each with `columns.len()` values.
    pub rows: Vec<Vec<f64>>,
    /// `[[xlo, xhi], [ylo, yhi], [zlo, zhi]]` from `ITEM: BOX BOUNDS` (zeros if absent;
    /// for a triclinic box the bounding-box values, tilt factors dropped).
    pub box_bounds: [[f64; 2]; 3],
}

impl DumpFrame {
    /// Index of a column by exact name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// Index of the first of `n` consecutive columns that make one vector, named from `first`:
    /// `x` / `vx` / `omegax` ... (the last letter x, then y, z) or `c_bx[1]` ... (`[1]`, then
    /// `[2]`, ...). `None` unless all `n` are there in that order (so `k + 1`, ..., `k + n - 1`
    /// can be indexed).
    pub fn vector_index(&self, first: &str, n: usize) -> Option<usize> {
        let k = self.column_index(first)?;
        let names = vector_names(first, n)?;
        (self.columns.get(k..k + n)? == names.as_slice()).then_some(k)
    }

    /// All values of one column, in row order.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.column_index(name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// The rows sorted by the `id` column (ascending). `None` if there is no `id` column.
    pub fn by_id(&self) -> Option<Vec<&[f64]>> {
        let k = self.column_index("id")?;
        let mut rows: Vec<&[f64]> = self.rows.iter().map(|r| r.as_slice()).collect();
        rows.sort_by(|a, b| a[k].total_cmp(&b[k]));
        Some(rows)
    }

    /// The row whose `id` column equals `id`.
    pub fn row_by_id(&self, id: u64) -> Option<&[f64]> {
        let k = self.column_index("id")?;
        self.rows
            .iter()
            .find(|r| r[k] == id as f64)
            .map(|r| r.as_slice())
    }

    /// Value of column `name` in the row with atom id `id`.
    pub fn value(&self, id: u64, name: &str) -> Option<f64> {
        let k = self.column_index(name)?;
        self.row_by_id(id).map(|r| r[k])
    }

    /// Number of rows (atoms or local entries).
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True if the frame has no rows (e.g. a `dump local` frame with no contacts).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// The names of an `n`-vector's columns from its first (see [`DumpFrame::vector_index`]).
pub fn vector_names(first: &str, n: usize) -> Option<Vec<String>> {
    if let Some(base) = first.strip_suffix("[1]") {
        return Some((1..=n).map(|i| format!("{base}[{i}]")).collect());
    }
    let base = first.strip_suffix('x')?;
    (n <= 3).then(|| ["x", "y", "z"][..n].iter().map(|c| format!("{base}{c}")).collect())
}

/// The frame with the given step, if any.
pub fn find_step(frames: &[DumpFrame], step: u64) -> Option<&DumpFrame> {
    frames.iter().find(|f| f.step == step)
}

/// A parse or I/O failure.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DumpError {
    /// Reading the file failed.
    Io { path: String, message: String },
    /// The text is malformed at `line` (1-based; the line after the last one for a
    /// truncated input).
    Parse { line: usize, message: String },
}

impl DumpError {
    fn at(line: usize, message: impl Into<String>) -> Self {
        DumpError::Parse {
            line,
            message: message.into(),
        }
    }

    /// The 1-based line number of a parse error (`None` for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            DumpError::Parse { line, .. } => Some(*line),
            DumpError::Io { .. } => None,
        }
    }
}

impl fmt::Display for DumpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DumpError::Io { path, message } => write!(f, "{path}: {message}"),
            DumpError::Parse { line, message } => write!(f, "line {line}: {message}"),
        }
    }
}

impl std::error::Error for DumpError {}

/// Parse one number as LIGGGHTS prints it (`%d`, `%g`, `%.17g`, also `nan`, `-nan`, `inf`: a
/// run that blew up prints them, and `validate` fails the row that meets one, naming it). A
/// numeral past the range of an f64 (`1e999`, which Rust's parser reads as infinity) is not a
/// number LIGGGHTS writes: refused.
fn parse_f64(tok: &str) -> Option<f64> {
    if let Ok(v) = tok.parse::<f64>() {
        if v.is_infinite() && !tok.to_ascii_lowercase().contains("inf") {
            return None;
        }
        return Some(v);
    }
    match tok.to_ascii_lowercase().as_str() {
        "-nan" | "+nan" => Some(f64::NAN),
        _ => None,
    }
}

/// Columns that hold ids (LIGGGHTS atom ids, and the body ids of `compute multisphere property
/// id_multisphere` as the decks name it): read strictly as integers from 1 to 2^53 (exact as
/// `f64`), so that `as u64` on them is exact; "1.5", "-1", "0" or an id past 2^53 is an error.
pub const ID_COLUMNS: [&str; 2] = ["id", "c_bid"];

/// Largest id: 2^53, the last integer from which every smaller one is exact in an `f64`.
pub const MAX_ID: u64 = 1 << 53;

/// An id token: decimal digits only, 1 to [`MAX_ID`].
fn parse_id(tok: &str) -> Option<u64> {
    if tok.is_empty() || !tok.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    tok.parse::<u64>().ok().filter(|v| (1..=MAX_ID).contains(v))
}

/// Line cursor with 1-based numbering.
struct Lines<'a> {
    lines: Vec<&'a str>,
    pos: usize,
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        Lines {
            lines: text.lines().collect(),
            pos: 0,
        }
    }
    /// 1-based number of the next line to be read.
    fn next_no(&self) -> usize {
        self.pos + 1
    }
    fn next(&mut self, what: &str) -> Result<(usize, &'a str), DumpError> {
        match self.lines.get(self.pos) {
            Some(l) => {
                self.pos += 1;
                Ok((self.pos, l.trim_end_matches('\r')))
            }
            None => Err(DumpError::at(
                self.pos + 1,
                format!("unexpected end of input, expected {what}"),
            )),
        }
    }
    fn peek(&self) -> Option<&'a str> {
        self.lines.get(self.pos).map(|l| l.trim_end_matches('\r'))
    }
    fn at_end_ignoring_blank(&self) -> bool {
        self.lines[self.pos..].iter().all(|l| l.trim().is_empty())
    }
}

fn parse_count(no: usize, line: &str, what: &str) -> Result<usize, DumpError> {
    line.trim().parse::<usize>().map_err(|_| {
        DumpError::at(
            no,
            format!(
                "expected {what} (a non-negative integer), found {:?}",
                line.trim()
            ),
        )
    })
}

/// Parse the text of a `dump custom` or `dump local` file into frames, in file order.
pub fn read_dump_custom(text: &str) -> Result<Vec<DumpFrame>, DumpError> {
    let mut lines = Lines::new(text);
    let mut frames = Vec::new();
    while !lines.at_end_ignoring_blank() {
        // skip blank lines between frames
        while lines.peek().is_some_and(|l| l.trim().is_empty()) {
            lines.pos += 1;
        }
        let (no, l) = lines.next("ITEM: TIMESTEP")?;
        if l.trim() != "ITEM: TIMESTEP" {
            return Err(DumpError::at(
                no,
                format!("expected \"ITEM: TIMESTEP\", found {:?}", l),
            ));
        }
        let (no, l) = lines.next("the time step")?;
        let step = l.trim().parse::<u64>().map_err(|_| {
            DumpError::at(
                no,
                format!("expected the time step (an integer), found {:?}", l.trim()),
            )
        })?;

        let mut count: Option<usize> = None;
        let mut count_no = 0;
        let mut box_bounds = [[0.0f64; 2]; 3];
        let columns: Vec<String>;
        let header_no;
        loop {
            let (no, l) = lines.next("an ITEM line")?;
            let t = l.trim();
            if let Some(rest) = t.strip_prefix("ITEM: NUMBER OF ") {
                if rest != "ATOMS" && rest != "ENTRIES" {
                    return Err(DumpError::at(no, format!("unknown item {:?}", t)));
                }
                let (no2, l2) = lines.next("the number of rows")?;
                count = Some(parse_count(no2, l2, "the number of rows")?);
                count_no = no2;
            } else if t.starts_with("ITEM: BOX BOUNDS") {
                for b in box_bounds.iter_mut() {
                    let (no2, l2) = lines.next("a box bounds line")?;
                    let toks: Vec<&str> = l2.split_whitespace().collect();
                    if toks.len() < 2 || toks.len() > 3 {
                        return Err(DumpError::at(
                            no2,
                            format!("expected \"lo hi\" (or \"lo hi tilt\"), found {:?}", l2),
                        ));
                    }
                    for (k, tok) in toks.iter().take(2).enumerate() {
                        b[k] = parse_f64(tok).ok_or_else(|| {
                            DumpError::at(no2, format!("box bound {:?} is not a number", tok))
                        })?;
                    }
                    if toks.len() == 3 && parse_f64(toks[2]).is_none() {
                        return Err(DumpError::at(
                            no2,
                            format!("tilt factor {:?} is not a number", toks[2]),
                        ));
                    }
                }
            } else if t == "ITEM: TIME" || t == "ITEM: UNITS" {
                lines.next("the value of ITEM: TIME/UNITS")?;
            } else if let Some(rest) = t
                .strip_prefix("ITEM: ATOMS")
                .or_else(|| t.strip_prefix("ITEM: ENTRIES"))
            {
                if !rest.is_empty() && !rest.starts_with(char::is_whitespace) {
                    return Err(DumpError::at(no, format!("unknown item {:?}", t)));
                }
                columns = rest.split_whitespace().map(str::to_string).collect();
                if columns.is_empty() {
                    return Err(DumpError::at(no, "column header names no columns"));
                }
                header_no = no;
                break;
            } else {
                return Err(DumpError::at(
                    no,
                    format!("expected an ITEM line, found {:?}", l),
                ));
            }
        }
        let n = count.ok_or_else(|| {
            DumpError::at(
                header_no,
                "frame has no ITEM: NUMBER OF ATOMS/ENTRIES before its column header",
            )
        })?;

        // Every row is a line: a count past the lines left is a truncated file (or a wrong
        // count), and it must not size the allocation (a count of 1e17 would abort).
        let left = lines.lines.len() - lines.pos;
        if n > left {
            return Err(DumpError::at(
                lines.lines.len() + 1,
                format!(
                    "truncated frame (step {step}): line {count_no} announces {n} rows after the column header of line {header_no}, the file has only {left} more lines"
                ),
            ));
        }
        let ids: Vec<bool> = columns.iter().map(|c| ID_COLUMNS.contains(&c.as_str())).collect();
        let mut rows = Vec::with_capacity(n);
        for _ in 0..n {
            let (no, l) = lines.next(&format!("{n} rows after the column header of line {header_no}"))
                .map_err(|_| DumpError::at(lines.next_no(), format!(
                    "truncated frame (step {step}): expected {n} rows after line {header_no}, found {}", rows.len())))?;
            if l.trim_start().starts_with("ITEM:") {
                return Err(DumpError::at(no, format!(
                    "truncated frame (step {step}): expected {n} rows after line {header_no}, found {} before {:?}",
                    rows.len(), l.trim())));
            }
            let mut row = Vec::with_capacity(columns.len());
            for (k, tok) in l.split_whitespace().enumerate() {
                if ids.get(k) == Some(&true) {
                    row.push(parse_id(tok).ok_or_else(|| {
                        DumpError::at(
                            no,
                            format!(
                                "{} {tok:?} in column {} is not an id (an integer from 1 to 2^53)",
                                columns[k],
                                k + 1
                            ),
                        )
                    })? as f64);
                    continue;
                }
                let v = parse_f64(tok).ok_or_else(|| {
                    DumpError::at(
                        no,
                        format!(
                            "value {:?} in column {} ({}) is not a number",
                            tok,
                            k + 1,
                            columns
                                .get(k)
                                .map(String::as_str)
                                .unwrap_or("beyond the header")
                        ),
                    )
                })?;
                row.push(v);
            }
            if row.len() != columns.len() {
                return Err(DumpError::at(
                    no,
                    format!(
                        "row has {} values, the header of line {header_no} names {} columns",
                        row.len(),
                        columns.len()
                    ),
                ));
            }
            rows.push(row);
        }
        frames.push(DumpFrame {
            step,
            columns,
            rows,
            box_bounds,
        });
    }
    Ok(frames)
}

/// Read and parse a dump file (see [`read_dump_custom`]), of at most [`crate::input::DUMP`].
pub fn read_dump_file(path: &Path) -> Result<Vec<DumpFrame>, DumpError> {
    let text = crate::input::DUMP.read(path).map_err(|e| DumpError::Io {
        path: path.display().to_string(),
        message: e.reason,
    })?;
    read_dump_custom(&text)
}

/// [`read_dump_file`] with every error as text that starts with the file's path ("PATH: line N:
/// ..." or "PATH: the I/O error").
pub fn read_dump_path(path: &Path) -> Result<Vec<DumpFrame>, String> {
    read_dump_file(path).map_err(|e| match e {
        DumpError::Io { .. } => e.to_string(),
        DumpError::Parse { .. } => format!("{}: {e}", path.display()),
    })
}

/// One thermo table of a LIGGGHTS log (one `run`): the header (`Step ...`) and its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermoBlock {
    /// Column names as printed in the header, e.g. `Step`, `Atoms`, `KinEng`.
    pub columns: Vec<String>,
    /// Numeric rows, each with `columns.len()` values.
    pub rows: Vec<Vec<f64>>,
    /// 1-based line number of the header in the log.
    pub header_line: usize,
}

impl ThermoBlock {
    /// All values of one column, in row order.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
}

/// Parse the thermo tables of a `log.liggghts`: each starts at a header line whose first
/// word is `Step` and ends at the `Loop time ...` line. Lines inside a table that do not
/// start with a number (e.g. `WARNING: ...` or `INFO: ...` messages LIGGGHTS interleaves)
/// are skipped; a line that starts with a number must be a complete row.
/// One finished run of a LIGGGHTS log: "Loop time of T on P procs for N steps with M atoms".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopRun {
    pub wall_s: f64,
    pub steps: u64,
    pub atoms: usize,
}

/// Every "Loop time" line of a LIGGGHTS log, in order; an unreadable one (also a loop time that
/// is not a finite number of seconds >= 0) is an error.
pub fn read_loop_runs(text: &str) -> Result<Vec<LoopRun>, String> {
    text.lines()
        .filter(|l| l.starts_with("Loop time of"))
        .map(|line| {
            let w: Vec<&str> = line.split_whitespace().collect();
            let field = |k: usize| w.get(k).copied().ok_or_else(|| format!("unreadable LIGGGHTS loop line: {line}"));
            let bad = || format!("unreadable LIGGGHTS loop line: {line}");
            Ok(LoopRun {
                wall_s: field(3)?.parse().ok().filter(|t: &f64| t.is_finite() && *t >= 0.0).ok_or_else(bad)?,
                steps: field(8)?.parse().map_err(|_| bad())?,
                atoms: field(11)?.parse().map_err(|_| bad())?,
            })
        })
        .collect()
}

pub fn read_thermo_log(text: &str) -> Result<Vec<ThermoBlock>, DumpError> {
    let mut blocks = Vec::new();
    let mut current: Option<ThermoBlock> = None;
    for (i, raw) in text.lines().enumerate() {
        let no = i + 1;
        let l = raw.trim();
        let first = l.split_whitespace().next();
        match current.as_mut() {
            None => {
                if first == Some("Step") {
                    current = Some(ThermoBlock {
                        columns: l.split_whitespace().map(str::to_string).collect(),
                        rows: Vec::new(),
                        header_line: no,
                    });
                }
            }
            Some(block) => {
                if l.starts_with("Loop time") {
                    blocks.push(current.take().expect("block present"));
                    continue;
                }
                let Some(tok0) = first else { continue };
                if parse_f64(tok0).is_none() {
                    if tok0 == "Step" {
                        return Err(DumpError::at(no, format!(
                            "new thermo header before the \"Loop time\" line closing the table of line {}", block.header_line)));
                    }
                    continue; // interleaved message
                }
                let mut row = Vec::with_capacity(block.columns.len());
                for (k, tok) in l.split_whitespace().enumerate() {
                    let v = parse_f64(tok).ok_or_else(|| {
                        DumpError::at(
                            no,
                            format!(
                                "thermo value {:?} in column {} ({}) is not a number",
                                tok,
                                k + 1,
                                block
                                    .columns
                                    .get(k)
                                    .map(String::as_str)
                                    .unwrap_or("beyond the header")
                            ),
                        )
                    })?;
                    row.push(v);
                }
                if row.len() != block.columns.len() {
                    return Err(DumpError::at(
                        no,
                        format!(
                            "thermo row has {} values, the header of line {} names {}",
                            row.len(),
                            block.header_line,
                            block.columns.len()
                        ),
                    ));
                }
                block.rows.push(row);
            }
        }
    }
    if let Some(block) = current {
        return Err(DumpError::at(
            text.lines().count() + 1,
            format!(
                "thermo table of line {} is not closed by a \"Loop time\" line (truncated log?)",
                block.header_line
            ),
        ));
    }
    Ok(blocks)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n-0.01 0.01\n-0.01 0.01\n-0.01 0.01\nITEM: ATOMS id type x \n2 1 0.00080000000000000004 \n1 1 -0.00080000000000000004 \nITEM: TIMESTEP\n10\nITEM: NUMBER OF ENTRIES\n0\nITEM: BOX BOUNDS ff ff ff\n-0.01 0.01\n-0.01 0.01\n-0.01 0.01\nITEM: ENTRIES c_pl[1] c_pl[2] \n";

    #[test]
    fn reads_loop_lines_and_refuses_lost_atoms() {
        // The two runs of case (f)'s seed 1 before its box was widened: atoms lost in the second.
        let log = "Loop time of 233.679 on 1 procs for 283000 steps with 1912 atoms, finish time x\nstuff\nLoop time of 78.1812 on 1 procs for 135900 steps with 1649 atoms, finish time y\n";
        let runs = read_loop_runs(log).unwrap();
        assert_eq!(runs, vec![LoopRun { wall_s: 233.679, steps: 283000, atoms: 1912 }, LoopRun { wall_s: 78.1812, steps: 135900, atoms: 1649 }]);
        let e = crate::liggghts::shear_box::check_no_atoms_lost(log, 1912).unwrap_err();
        assert!(e.contains("1649 of 1912") && e.contains("run 2"), "{e}");
        assert!(crate::liggghts::shear_box::check_no_atoms_lost(&log.replace("1649", "1912"), 1912).is_ok());
        assert!(crate::liggghts::shear_box::check_no_atoms_lost("no runs", 1912).is_err());
        assert!(read_loop_runs("Loop time of x on 1 procs for 3 steps with 2 atoms").is_err());
    }

    #[test]
    fn parses_frames() {
        let f = read_dump_custom(GOOD).unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].step, 0);
        assert_eq!(f[1].step, 10);
        assert_eq!(f[0].columns, vec!["id", "type", "x"]);
        assert_eq!(f[0].box_bounds, [[-0.01, 0.01]; 3]);
        assert_eq!(f[0].by_id().unwrap()[0][2], -8.0e-4);
        assert_eq!(f[0].value(2, "x"), Some(8.0e-4));
        assert!(f[1].is_empty());
        assert_eq!(f[1].columns, vec!["c_pl[1]", "c_pl[2]"]);
    }

    #[test]
    fn errors_name_lines() {
        let bad = GOOD.replace("0.00080000000000000004", "0.0008x");
        assert_eq!(read_dump_custom(&bad).unwrap_err().line(), Some(10));
        let trunc: String = GOOD.lines().take(10).collect::<Vec<_>>().join("\n");
        assert_eq!(read_dump_custom(&trunc).unwrap_err().line(), Some(11));
        let short = GOOD.replace("2 1 0.00080000000000000004 ", "2 1");
        assert_eq!(read_dump_custom(&short).unwrap_err().line(), Some(10));
        assert!(read_dump_custom("ITEM: TIMESTEP\nabc\n").is_err());
        assert!(read_dump_custom("hello\n").is_err());
        assert!(read_dump_custom("").unwrap().is_empty());
    }

    #[test]
    fn thermo() {
        let log = "thermo 100\n    Step    Atoms         KinEng \n       0        2  2.7611654e-07 \nWARNING: something\n     100        2  2.7611654e-07 \nLoop time of 0.01 on 1 procs\n";
        let b = read_thermo_log(log).unwrap();
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].header_line, 2);
        assert_eq!(b[0].column("Step").unwrap(), vec![0.0, 100.0]);
        assert!(read_thermo_log(&log.replace("Loop time of 0.01 on 1 procs\n", "")).is_err());
        assert_eq!(
            read_thermo_log(&log.replace(" 2.7611654e-07 \nWARN", " 2.7x \nWARN"))
                .unwrap_err()
                .line(),
            Some(3)
        );
    }
}
