//! What a command-line user expects of `antplan`: shell completions for every subcommand, a man
//! page, and `--version` with the git revision it was built from.

use std::process::{Command, Output};

fn antplan(args: &[&str]) -> Output {
    let out = crate::common::antplan(args);
    assert!(
        out.status.success(),
        "antplan {args:?}: exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The subcommands, from `antplan --help` (so that a new one is checked without editing this).
fn subcommands() -> Vec<String> {
    let help = String::from_utf8(antplan(&["--help"]).stdout).unwrap();
    let list = help
        .split("Commands:")
        .nth(1)
        .expect("a Commands: section")
        .split("Options:")
        .next()
        .unwrap();
    let names: Vec<String> = list
        .lines()
        .filter_map(|l| l.strip_prefix("  "))
        .filter(|l| !l.starts_with(' '))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| *n != "help")
        .map(str::to_string)
        .collect();
    assert!(names.len() >= 12, "{names:?}");
    names
}

#[test]
fn the_bash_completion_script_is_valid_and_completes_every_subcommand() {
    let script = String::from_utf8(antplan(&["completions", "bash"]).stdout).unwrap();
    for name in subcommands() {
        assert!(
            script.contains(&format!("antplan,{name})")),
            "no completion for `{name}`"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("antplan.bash");
    std::fs::write(&path, &script).unwrap();
    let check = Command::new("bash").arg("-n").arg(&path).output();
    match check {
        Ok(out) => assert!(
            out.status.success(),
            "bash -n: {}",
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(e) => panic!("bash is needed for this test: {e}"),
    }
    // Sourcing it registers the completion function for `antplan`.
    let out = Command::new("bash")
        .arg("-c")
        .arg(format!("source {} && complete -p antplan", path.display()))
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("antplan"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn every_shell_gets_a_script_naming_the_subcommands() {
    let names = subcommands();
    for shell in ["zsh", "fish", "powershell", "elvish"] {
        let script = String::from_utf8(antplan(&["completions", shell]).stdout).unwrap();
        for name in &names {
            assert!(script.contains(name.as_str()), "{shell}: no `{name}`");
        }
    }
    let out = Command::new(env!("CARGO_BIN_EXE_antplan"))
        .args(["completions", "tcsh"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "an unknown shell is bad input");
}

#[test]
fn the_help_of_the_new_commands_says_where_their_output_goes() {
    let help = String::from_utf8(antplan(&["completions", "--help"]).stdout).unwrap();
    for want in [
        "bash, zsh, fish, powershell or elvish",
        "antplan completions bash > ~/.local/share/bash-completion/completions/antplan",
        "antplan completions fish > ~/.config/fish/completions/antplan.fish",
    ] {
        assert!(help.contains(want), "`{want}` missing from:\n{help}");
    }
    let help = String::from_utf8(antplan(&["man", "--help"]).stdout).unwrap();
    for want in [
        "antplan man | man -l -",
        "antplan-SUBCOMMAND.1",
        "-o, --output <DIR>",
    ] {
        assert!(help.contains(want), "`{want}` missing from:\n{help}");
    }
    let help = String::from_utf8(antplan(&["export-terrain", "--help"]).stdout).unwrap();
    for want in [
        "APM/TERRAIN",
        "TERRAIN_SPACING",
        "--spacing-m",
        "--margin-m",
        "left out",
    ] {
        assert!(help.contains(want), "`{want}` missing from:\n{help}");
    }
}

#[test]
fn the_man_page_is_roff_with_every_subcommand() {
    let page = String::from_utf8(antplan(&["man"]).stdout).unwrap();
    assert!(
        page.lines().any(|l| l.starts_with(".TH antplan 1")),
        "no .TH line"
    );
    assert!(page.contains(".SH SUBCOMMANDS"), "no SUBCOMMANDS section");
    for name in subcommands() {
        assert!(
            page.contains(&format!("antplan\\-{}", name.replace('-', "\\-"))),
            "the man page does not list `{name}`"
        );
    }
    // One page per subcommand with -o.
    let dir = tempfile::tempdir().unwrap();
    antplan(&["man", "-o", dir.path().to_str().unwrap()]);
    for name in subcommands() {
        let p = dir.path().join(format!("antplan-{name}.1"));
        let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(text.contains(".TH"), "{}", p.display());
    }
    assert!(dir.path().join("antplan.1").is_file());
}

/// `antplan 0.1.0 (1a2b3c4)`, `(1a2b3c4-dirty)` or `(unknown)` outside a git checkout.
#[test]
fn version_has_the_crate_version_and_the_git_revision() {
    let line = String::from_utf8(antplan(&["--version"]).stdout).unwrap();
    let line = line.trim_end();
    let rest = line
        .strip_prefix(&format!("antplan {} (", env!("CARGO_PKG_VERSION")))
        .and_then(|r| r.strip_suffix(')'))
        .unwrap_or_else(|| panic!("`{line}`: not `antplan VERSION (REVISION)`"));
    let hash = rest.strip_suffix("-dirty").unwrap_or(rest);
    assert!(
        rest == "unknown"
            || ((7..=40).contains(&hash.len()) && hash.bytes().all(|b| b.is_ascii_hexdigit())),
        "`{rest}` is not a revision"
    );
    // In a checkout with git, it is HEAD's.
    if let Ok(out) = Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
    {
        if out.status.success() {
            let head = String::from_utf8_lossy(&out.stdout).trim().to_string();
            assert_eq!(hash, head, "{line}");
        }
    }
}
