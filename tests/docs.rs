//! The documents stay true to the tree: every relative link and every repository path they name
//! exists, and every `granalign` command line they show parses.
//!
//! Data-driven: the documents are README.md, BENCHMARKS.md, ARCHITECTURE.md, model/README.md,
//! validation/liggghts/README.md and every `.md` under docs/ (found by walking it, so a document
//! or a link added there is checked without editing this file). A command is a line of a code
//! block (indented by four spaces or fenced) or an inline code span that starts with `granalign `,
//! `cargo run --release -- ` or `target/release/granalign `; it parses when the built binary,
//! given its words up to a `#` comment with `--help` appended, prints its help and exits 0
//! (clap rejects an unknown subcommand, an unknown option or a bad option value before it reaches
//! `--help`). Optional parts written `[--flag]` count as given.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The documents checked, relative to the repository root.
fn documents() -> Vec<PathBuf> {
    let mut docs: Vec<PathBuf> = ["README.md", "BENCHMARKS.md", "ARCHITECTURE.md", "model/README.md", "validation/liggghts/README.md"]
        .iter()
        .map(PathBuf::from)
        .collect();
    fn walk(dir: &Path, rel: &Path, out: &mut Vec<PathBuf>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())).map(|e| e.unwrap().path()).collect();
        entries.sort();
        for p in entries {
            let name = rel.join(p.file_name().unwrap());
            if p.is_dir() {
                walk(&p, &name, out);
            } else if p.extension().is_some_and(|e| e == "md") {
                out.push(name);
            }
        }
    }
    walk(&root().join("docs"), Path::new("docs"), &mut docs);
    docs
}

fn read(doc: &Path) -> String {
    std::fs::read_to_string(root().join(doc)).unwrap_or_else(|e| panic!("{}: {e}", doc.display()))
}

/// Targets of markdown links `[text](target)` that point into the repository (not a URL, not a
/// bare `#anchor`), without their `#anchor`.
fn relative_links(text: &str) -> Vec<String> {
    let mut links = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        let after = &rest[i + 2..];
        let Some(end) = after.find(')') else { break };
        let target = after[..end].trim();
        let target = target.split_whitespace().next().unwrap_or("");
        let is_url = target.contains("://") || target.starts_with("mailto:");
        let path = target.split('#').next().unwrap_or("");
        if !is_url && !path.is_empty() {
            links.push(path.to_string());
        }
        rest = &after[end..];
    }
    links
}

/// The repository's top-level directories whose paths the documents name in running text.
const TOP_DIRS: &[&str] = &["engine", "model", "scenarios", "src", "tests", "benches", "examples", "docs", "validation", ".ci"];

fn path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '/' | '-')
}

/// Words that name a repository path: they start with one of [`TOP_DIRS`] and a `/` at a word
/// boundary, or are a top-level `*.md` or `Cargo.toml`. A path stops at the first character that
/// cannot be in one (so `validation/liggghts/<case>/` names `validation/liggghts/`, and
/// `tests/team.rs::name` names `tests/team.rs`); trailing dots and dashes are dropped.
fn named_paths(text: &str) -> Vec<String> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let starts = path_char(chars[i]) && (i == 0 || !path_char(chars[i - 1]));
        if !starts {
            i += 1;
            continue;
        }
        let mut j = i;
        while j < chars.len() && path_char(chars[j]) {
            j += 1;
        }
        let word: String = chars[i..j].iter().collect();
        let word = word.trim_end_matches(['.', '-']).to_string();
        let top = word.split('/').next().unwrap_or("");
        let in_dir = word.contains('/') && TOP_DIRS.contains(&top);
        let top_file = !word.contains('/') && (word == "Cargo.toml" || (word.ends_with(".md") && word.chars().next().is_some_and(|c| c.is_ascii_uppercase())));
        // A glob or a placeholder (`scaling-*`, `NNNN-title.md`) is not a path, nor is a file of
        // LIGGGHTS's source tree (`src/fix_move.cpp`), which the validation notes cite.
        let placeholder = chars.get(j).is_some_and(|&c| c == '*') || word.contains("NNNN");
        let liggghts_source = word.starts_with("src/") && (word.ends_with(".h") || word.ends_with(".cpp"));
        if (in_dir || top_file) && !placeholder && !liggghts_source {
            out.push(word);
        }
        i = j;
    }
    out
}

/// Whether a path named in `doc` exists, relative to the repository root or to the document's
/// own directory.
fn exists(doc: &Path, path: &str) -> bool {
    let dir = doc.parent().unwrap_or(Path::new(""));
    root().join(path).exists() || root().join(dir).join(path).exists()
}

/// Every link or named path of the documents that does not exist, as "doc: path".
fn missing_paths(docs: &[PathBuf]) -> Vec<String> {
    let mut missing = Vec::new();
    for doc in docs {
        let text = read(doc);
        for link in relative_links(&text) {
            if !exists(doc, &link) {
                missing.push(format!("{}: link {link}", doc.display()));
            }
        }
        for path in named_paths(&text) {
            if !exists(doc, &path) {
                missing.push(format!("{}: path {path}", doc.display()));
            }
        }
    }
    missing
}

#[test]
fn every_link_and_named_path_exists() {
    let docs = documents();
    assert!(docs.len() >= 8, "too few documents found: {docs:?}");
    let missing = missing_paths(&docs);
    assert!(missing.is_empty(), "the documents name paths that do not exist:\n{}", missing.join("\n"));
}

#[test]
fn the_path_check_sees_what_it_must() {
    // The parts the test stands on, on text whose answer is known.
    let text = "See [the model](model/README.md#numerics), [x](https://a.b/c), [y](#top),\n\
                `engine/src/shape.rs`, tests/team.rs::name, validation/liggghts/<case>/ and\n\
                target/release/deps/scaling-* and docs/decisions/NNNN-title.md and README.md,\n\
                LIGGGHTS's src/fix_move.cpp.\n\
                Not a path: out/quick-rods, DIR/summary.json, see engine.";
    assert_eq!(relative_links(text), ["model/README.md"]);
    assert_eq!(named_paths(text), ["model/README.md", "engine/src/shape.rs", "tests/team.rs", "validation/liggghts/", "README.md"]);
    // A broken link and a broken path are reported.
    let doc = root().join("target/docs-test-broken.md");
    std::fs::create_dir_all(doc.parent().unwrap()).unwrap();
    std::fs::write(&doc, "[gone](nowhere/no-such-file.md) and `engine/src/no_such.rs`\n").unwrap();
    let missing = missing_paths(&[PathBuf::from("target/docs-test-broken.md")]);
    assert_eq!(missing.len(), 2, "{missing:?}");
}

/// Command lines shown in `text`: each as its words after the program, without a `#` comment.
fn command_lines(text: &str) -> Vec<Vec<String>> {
    const PREFIXES: &[&str] = &["granalign ", "cargo run --release -- ", "target/release/granalign "];
    let mut candidates: Vec<String> = Vec::new();
    let mut prose = String::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || line.starts_with("    ") {
            candidates.push(line.trim().to_string());
        } else {
            prose.push_str(line);
            prose.push('\n');
        }
    }
    // Inline code spans, which may run over a line break.
    for (k, span) in prose.split('`').enumerate() {
        if k % 2 == 1 {
            candidates.push(span.split_whitespace().collect::<Vec<_>>().join(" "));
        }
    }
    let mut out = Vec::new();
    for c in candidates {
        // An environment prefix (`RAYON_NUM_THREADS=1 granalign ...`) is not part of the command.
        let c = c.split_whitespace().skip_while(|w| w.contains('=') && !w.starts_with('-')).collect::<Vec<_>>().join(" ");
        let Some(rest) = PREFIXES.iter().find_map(|p| c.strip_prefix(p)) else { continue };
        let rest = rest.split(" #").next().unwrap_or("");
        // The command ends at a shell operator (`| head -0`, `> /dev/full`); a `|` inside
        // brackets separates alternatives (`[--quick | --paper]`) and is dropped.
        let mut depth = 0i32;
        let mut words: Vec<String> = Vec::new();
        for w in rest.split_whitespace() {
            let opens = w.starts_with('[');
            if opens {
                depth += 1;
            }
            let ends = (w == "|" && depth == 0) || [">", ">>", "2>", "<", "&&", ";"].contains(&w) || w.starts_with('>') || w.starts_with("2>");
            if ends {
                break;
            }
            if w.ends_with(']') {
                depth -= 1;
            }
            let w = w.trim_matches(['[', ']']);
            if !w.is_empty() && w != "|" {
                words.push(w.to_string());
            }
        }
        if words.first().is_some_and(|w| w.chars().next().is_some_and(|c| c.is_ascii_lowercase())) {
            out.push(words);
        }
    }
    out
}

#[test]
fn the_command_scan_sees_what_it_must() {
    let text = "    granalign model steady --rg 0.6 --json   # steady A\n\
                Run `granalign validate [--quick]` or `cargo bench --bench scaling`.\n\
                ```\nRAYON_NUM_THREADS=1 cargo run --release -- bench --tile 8\n```\n\
                `granalign model steady --rg 0.6 | head -0` and `granalign validate > /dev/full` and `granalign reproduce [--quick | --paper] --out DIR`\n";
    assert_eq!(
        command_lines(text),
        vec![
            vec!["model", "steady", "--rg", "0.6", "--json"],
            vec!["bench", "--tile", "8"],
            vec!["validate", "--quick"],
            vec!["model", "steady", "--rg", "0.6"],
            vec!["validate"],
            vec!["reproduce", "--quick", "--paper", "--out", "DIR"],
        ]
    );
}

fn parses(words: &[String]) -> Result<(), String> {
    let out = Command::new(env!("CARGO_BIN_EXE_granalign")).args(words).arg("--help").output().map_err(|e| e.to_string())?;
    if out.status.success() && String::from_utf8_lossy(&out.stdout).contains("Usage") {
        Ok(())
    } else {
        Err(String::from_utf8_lossy(&out.stderr).lines().next().unwrap_or("").to_string())
    }
}

#[test]
fn every_command_shown_parses() {
    let mut commands = Vec::new();
    for doc in documents() {
        for words in command_lines(&read(&doc)) {
            commands.push((doc.clone(), words));
        }
    }
    let readme: Vec<_> = commands.iter().filter(|(d, _)| d == Path::new("README.md")).collect();
    // The README's set-up command and its list of commands.
    assert!(readme.len() >= 8, "the README shows only {} commands", readme.len());
    let mut failures = Vec::new();
    for (doc, words) in &commands {
        if let Err(e) = parses(words) {
            failures.push(format!("{}: granalign {}: {e}", doc.display(), words.join(" ")));
        }
    }
    assert!(failures.is_empty(), "commands that do not parse:\n{}", failures.join("\n"));
    // The check can fail: an unknown subcommand and an unknown option are refused.
    assert!(parses(&["no-such-command".into()]).is_err());
    assert!(parses(&["bench".into(), "--no-such-option".into()]).is_err());
}

#[test]
fn the_readme_set_up_is_the_two_commands() {
    // CI (`.ci/run`) and users rely on exactly these two.
    let readme = read(Path::new("README.md"));
    let start = readme.find("\n## Set-up\n").expect("a Set-up section");
    let rest = &readme[start + 1..];
    let section = &rest[..rest[3..].find("\n## ").map_or(rest.len(), |i| i + 3)];
    let commands: Vec<&str> = section.lines().filter(|l| l.starts_with("    ")).map(str::trim).collect();
    assert_eq!(
        commands,
        ["cargo run --release -- run scenarios/presets/quick-rods-0.6.toml --out out/quick-rods", "cargo test --release --workspace"]
    );
}
