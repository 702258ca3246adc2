//! The `sge` command line itself: the exit-code table of docs/runtime.md
//! ("Exit codes") for each kind of outcome, one clear message for a user
//! error (no backtrace, even with `RUST_BACKTRACE=1`), and help text
//! without source or doc paths.

use std::path::Path;
use std::process::{Command, Output};

const SGE: &str = env!("CARGO_BIN_EXE_sge");

fn sge(args: &[&str]) -> Output {
    Command::new(SGE)
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .env("RUST_LIB_BACKTRACE", "1")
        .output()
        .expect("sge runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The table of docs/runtime.md's "Exit codes" section: `(code, name)`.
fn documented_codes() -> Vec<(i32, String)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/runtime.md");
    let md = std::fs::read_to_string(&path).unwrap();
    let section = md
        .split("\n## Exit codes\n")
        .nth(1)
        .expect("docs/runtime.md has an `## Exit codes` section")
        .split("\n## ")
        .next()
        .unwrap();
    section
        .lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l
                .trim()
                .trim_matches('|')
                .split('|')
                .map(str::trim)
                .collect();
            let code = cells.first()?.parse().ok()?;
            Some((code, cells.get(1)?.trim_matches('`').to_string()))
        })
        .collect()
}

#[test]
fn each_outcome_exits_with_its_documented_code() {
    let table = documented_codes();
    let code_of = |name: &str| {
        table
            .iter()
            .find(|(_, n)| n == name)
            .unwrap_or_else(|| panic!("{name} is not in the table: {table:?}"))
            .0
    };
    assert_eq!(
        table.iter().map(|(c, _)| *c).collect::<Vec<_>>(),
        [0, 1, 2, 3],
        "{table:?}"
    );
    // OK: the command did its work.
    let o = sge(&["graph", "--topics"]);
    assert_eq!(o.status.code(), Some(code_of("OK")), "{}", text(&o));
    let o = sge(&["--help"]);
    assert_eq!(o.status.code(), Some(code_of("OK")), "{}", text(&o));
    // USAGE: clap refuses the command line.
    let o = sge(&["run", "--no-such-option"]);
    assert_eq!(o.status.code(), Some(code_of("USAGE")), "{}", text(&o));
    let o = sge(&["no-such-command"]);
    assert_eq!(o.status.code(), Some(code_of("USAGE")), "{}", text(&o));
    // FAILED: a check that fails, and an error.
    let dir = std::env::temp_dir().join(format!("sge-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let broken = dir.join("broken.toml");
    std::fs::write(
        &broken,
        "[[process]]\nname = \"core\"\nbinary = \"sge-core\"\nsubscribes = [{ topic = \"sge/mocap/frame\", type = \"sge::MocapFrame\" }]\n",
    )
    .unwrap();
    let o = sge(&["graph", "--graph", broken.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(code_of("FAILED")), "{}", text(&o));
    let o = sge(&["session", "--box", "/nonexistent/box.toml"]);
    assert_eq!(o.status.code(), Some(code_of("FAILED")), "{}", text(&o));
    // DIFFERS is `sge replay --learner` on a changed learner: checked by
    // tests/tests/introspection (it needs a recorded run).
    assert_eq!(code_of("DIFFERS"), 3);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_user_error_is_one_line_with_its_fix_and_no_backtrace() {
    for (args, says) in [
        (
            vec!["session", "--box", "/nonexistent/box.toml"],
            "/nonexistent/box.toml",
        ),
        (vec!["run", "--prefix", "bad/prefix"], "ending in '_'"),
        (
            vec!["session", "--minutes=-1"],
            "--minutes must be a positive number",
        ),
        (vec!["experiment", "--seeds", "5..3"], "empty seed range"),
    ] {
        let o = sge(&args);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(err.starts_with("sge: error: "), "{args:?}: {err}");
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: more than one line:\n{err}"
        );
        for noise in [
            "Backtrace",
            "stack backtrace",
            "Caused by",
            "panicked",
            "src/",
        ] {
            assert!(!err.contains(noise), "{args:?}: {noise:?} in\n{err}");
        }
    }
}

/// Every subcommand path of `sge` (`run`, `vicon listen`, …) from the help.
fn subcommands(prefix: &[&str]) -> Vec<Vec<String>> {
    let mut args: Vec<&str> = prefix.to_vec();
    args.push("--help");
    let help = String::from_utf8_lossy(&sge(&args).stdout).to_string();
    let Some(list) = help.split("Commands:\n").nth(1) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for line in list.lines() {
        if !line.starts_with("  ") || line.trim().is_empty() {
            break;
        }
        let name = line.split_whitespace().next().unwrap();
        if name == "help" {
            continue;
        }
        let mut path: Vec<String> = prefix.iter().map(|s| s.to_string()).collect();
        path.push(name.to_string());
        out.push(path.clone());
        let p: Vec<&str> = path.iter().map(String::as_str).collect();
        out.extend(subcommands(&p));
    }
    out
}

#[test]
fn help_text_names_no_source_or_doc_path() {
    let all = subcommands(&[]);
    assert!(
        all.len() >= 25,
        "only {} subcommands found: {all:?}",
        all.len()
    );
    let mut bad = Vec::new();
    for path in std::iter::once(Vec::new()).chain(all) {
        let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
        args.push("--help");
        let help = String::from_utf8_lossy(&sge(&args).stdout).to_string();
        for line in help.lines() {
            let paths = [".rs", "src/", "tools/", "docs/", ".md", "services/", "hal/"];
            if paths.iter().any(|p| line.contains(p)) {
                bad.push(format!("sge {}: {}", path.join(" "), line.trim()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "help lines with source or doc paths:\n{}",
        bad.join("\n")
    );
}
