//! The README's and the reference pages' (`docs/*.md`) samples are what the binary prints today:
//! each fenced block after a `<!-- sample: antplan ... -->` comment must appear, line for line and
//! in one run, in the output (stdout, then stderr) of the last command of the comment. Commands are
//! joined by ` && `; `$TMP` is a fresh temporary folder; each must succeed, except the last where
//! the comment says `<!-- sample (exit N): ... -->`, which must exit with N. And every relative link of those pages
//! leads somewhere: the file exists, and an anchor names a heading of it.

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
            .strip_prefix("<!-- sample")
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

/// Runs the sample's commands (`: antplan ...` or `(exit N): antplan ...`); the last one's output.
fn run(sample: &str, tmp: &Path) -> Vec<String> {
    let (want, cmds) = match sample.split_once(':') {
        Some(("", cmds)) => (0, cmds),
        Some((exit, cmds)) => {
            let n = exit
                .trim()
                .strip_prefix("(exit ")
                .and_then(|e| e.strip_suffix(')'))
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| {
                    panic!("a sample comment: `sample:` or `sample (exit N):`: {sample}")
                });
            (n, cmds)
        }
        None => panic!("a sample comment without `:`: {sample}"),
    };
    let cmds: Vec<&str> = cmds.trim().split(" && ").collect();
    let mut last = Vec::new();
    for (i, cmd) in cmds.iter().enumerate() {
        let cmd = cmd.replace("$TMP", tmp.to_str().unwrap());
        let mut words = cmd.split_whitespace();
        assert_eq!(words.next(), Some("antplan"), "{cmd}");
        let out = Command::new(env!("CARGO_BIN_EXE_antplan"))
            .args(words)
            .current_dir(repo())
            .output()
            .unwrap();
        let want = if i + 1 == cmds.len() { want } else { 0 };
        assert_eq!(
            out.status.code(),
            Some(want),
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

/// README.md and the reference pages, each with its path from the repository.
fn pages() -> Vec<(PathBuf, String)> {
    let mut paths = vec![repo().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(repo().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    assert!(docs.len() >= 5, "the reference pages in docs/: {docs:?}");
    paths.extend(docs);
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

#[test]
fn readme_samples_match_the_binary() {
    let mut total = 0;
    for (page, text) in pages() {
        for (cmds, block) in samples(&text) {
            total += 1;
            let tmp = tempfile::tempdir().unwrap();
            let output = run(&cmds, tmp.path());
            let found = output
                .windows(block.len())
                .any(|w| w.iter().zip(&block).all(|(a, b)| a == b));
            assert!(
                found,
                "{} sample of `{cmds}` is not what it prints:\n--- page\n{}\n--- binary\n{}",
                page.display(),
                block.join("\n"),
                output.join("\n")
            );
        }
    }
    assert!(total >= 6, "the samples were not found ({total})");
}

/// GitHub's anchor of a heading: lower case, punctuation but `-` and `_` dropped, spaces as `-`.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a page's headings (outside code blocks).
fn anchors(text: &str) -> Vec<String> {
    let mut code = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.starts_with("```") {
            code = !code;
        } else if !code && line.starts_with('#') {
            out.push(anchor(line.trim_start_matches('#')));
        }
    }
    out
}

#[test]
fn relative_links_of_the_pages_lead_somewhere() {
    let mut checked = 0;
    for (page, text) in pages() {
        let dir = page.parent().unwrap();
        // `[label](target)`, target without spaces; web links are not checked.
        for part in text.split("](").skip(1) {
            let Some(target) = part.split(')').next() else {
                continue;
            };
            if target.contains("://") || target.contains(' ') || target.starts_with("mailto:") {
                continue;
            }
            let (file, fragment) = target.split_once('#').unwrap_or((target, ""));
            let path = if file.is_empty() {
                page.clone()
            } else {
                dir.join(file)
            };
            assert!(
                path.exists(),
                "{}: link `{target}`: no {}",
                page.display(),
                path.display()
            );
            if !fragment.is_empty() {
                let target_text = std::fs::read_to_string(&path).unwrap();
                assert!(
                    anchors(&target_text).iter().any(|a| a == fragment),
                    "{}: link `{target}`: {} has no heading with that anchor",
                    page.display(),
                    path.display()
                );
            }
            checked += 1;
        }
    }
    assert!(checked >= 20, "the pages' links were not found ({checked})");
}
