//! The README's samples are what the binary prints today: each fenced block after a
//! `<!-- sample: antplan ... -->` comment must appear, line for line and in one run, in the output
//! (stdout, then stderr) of the last command of the comment. Commands are joined by ` && `; `$TMP`
//! is a fresh temporary folder.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// (commands, block lines) of every sample.
fn samples(readme: &str) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    let mut lines = readme.lines();
    while let Some(line) = lines.next() {
        let Some(cmd) = line
            .trim()
            .strip_prefix("<!-- sample:")
            .and_then(|l| l.strip_suffix("-->"))
        else {
            continue;
        };
        let fence = lines.next().unwrap_or_default();
        assert!(
            fence.starts_with("```"),
            "a sample comment needs a fenced block: {cmd}"
        );
        let block: Vec<String> = lines
            .by_ref()
            .take_while(|l| !l.starts_with("```"))
            .map(str::to_string)
            .collect();
        out.push((cmd.trim().to_string(), block));
    }
    out
}

fn run(cmds: &str, tmp: &Path) -> Vec<String> {
    let mut last = Vec::new();
    for cmd in cmds.split(" && ") {
        let cmd = cmd.replace("$TMP", tmp.to_str().unwrap());
        let mut words = cmd.split_whitespace();
        assert_eq!(words.next(), Some("antplan"), "{cmd}");
        let out = Command::new(env!("CARGO_BIN_EXE_antplan"))
            .args(words)
            .current_dir(repo())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{cmd}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        last = String::from_utf8_lossy(&out.stdout)
            .lines()
            .chain(String::from_utf8_lossy(&out.stderr).lines())
            .map(str::to_string)
            .collect();
    }
    last
}

#[test]
fn readme_samples_match_the_binary() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let samples = samples(&readme);
    assert!(samples.len() >= 6, "the README's samples were not found");
    for (cmds, block) in samples {
        let tmp = tempfile::tempdir().unwrap();
        let output = run(&cmds, tmp.path());
        let found = output
            .windows(block.len())
            .any(|w| w.iter().zip(&block).all(|(a, b)| a == b));
        assert!(
            found,
            "README sample of `{cmds}` is not what it prints:\n--- README\n{}\n--- binary\n{}",
            block.join("\n"),
            output.join("\n")
        );
    }
}
