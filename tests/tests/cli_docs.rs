//! The command line as `docs/cli.md` describes it, checked against what the programs accept
//! (their clap `--help`): every command of `gen`, `plant-sim` and `hil-bridge` has its section,
//! every option of a command is named in it, every documented command exists, and every command
//! takes `--json` (and `gen` and `plant-sim`, which draw progress, `--quiet`).

use tests::{root, run};

/// The programs and whether they take `--quiet`.
const PROGRAMS: [(&str, bool); 3] = [("gen", true), ("plant-sim", true), ("hil-bridge", false)];

/// Options every command has, documented once at the top of `docs/cli.md`.
const EVERYWHERE: [&str; 4] = ["--help", "--version", "--json", "--quiet"];

/// `program args.. --help`.
fn help(program: &str, args: &[&str]) -> String {
    let out = run(program, &[args, &["--help"]].concat());
    assert!(out.status.success(), "{program} {args:?} --help: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The subcommands a help text lists (without `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_owned)
        .collect()
}

/// The options a help text lists, each as its long name and its short one if it has one
/// (`["--output", "-o"]`).
fn options(help: &str) -> Vec<Vec<String>> {
    help.lines()
        .skip_while(|l| !l.starts_with("Options:"))
        .filter(|l| l.trim_start().starts_with('-'))
        .map(|l| {
            let words: Vec<&str> = l.split_whitespace().take(2).collect();
            let long = words.iter().find(|w| w.starts_with("--")).map(|w| w.to_string());
            let short = words.iter().find(|w| !w.starts_with("--")).map(|w| w.trim_end_matches(',').to_owned());
            long.into_iter().chain(short).collect()
        })
        .filter(|names: &Vec<String>| !names.is_empty() && names[0].starts_with("--"))
        .collect()
}

/// Whether `text` names `word` as a whole word (a command in a list like `lqr|dlqr`).
fn names(text: &str, word: &str) -> bool {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-')).any(|w| w == word)
}

/// Every command path of a program: `["design"]`, `["lti", "poles"]`, ...
fn commands(program: &str) -> Vec<Vec<String>> {
    subcommands(&help(program, &[]))
        .into_iter()
        .flat_map(|c| {
            let nested = subcommands(&help(program, &[&c]));
            if nested.is_empty() { vec![vec![c]] } else { nested.into_iter().map(|n| vec![c.clone(), n]).collect() }
        })
        .collect()
}

/// The text of the section whose heading names `` `program command ``: from that heading to
/// the next heading of the same or a higher level.
fn section<'d>(doc: &'d str, program: &str, command: &str) -> Option<&'d str> {
    let wanted = format!("`{program} {command}");
    let lines: Vec<(usize, &str)> = doc.match_indices('\n').map(|(i, _)| i + 1).map(|i| (i, &doc[i..])).collect();
    let (start, level) = lines.iter().find_map(|&(i, rest)| {
        let line = rest.lines().next().unwrap_or("");
        let hashes = line.chars().take_while(|c| *c == '#').count();
        (hashes >= 2 && (line.contains(&format!("{wanted} ")) || line.contains(&format!("{wanted}`"))))
            .then_some((i, hashes))
    })?;
    let end = lines
        .iter()
        .filter(|&&(i, _)| i > start)
        .find(|&&(_, rest)| {
            let hashes = rest.chars().take_while(|c| *c == '#').count();
            hashes > 0 && hashes <= level && rest[hashes..].starts_with(' ')
        })
        .map_or(doc.len(), |&(i, _)| i);
    Some(&doc[start..end])
}

#[test]
fn docs_cli_describes_every_command_and_option_the_programs_accept() {
    let doc = std::fs::read_to_string(root().join("docs/cli.md")).unwrap();
    let intro = &doc[..doc.find("\n## ").unwrap()];
    assert!(
        intro.contains("--json") && intro.contains("--quiet"),
        "the introduction names the options every command has"
    );
    let mut problems = Vec::new();
    for (program, quiet) in PROGRAMS {
        for path in commands(program) {
            let args: Vec<&str> = path.iter().map(String::as_str).collect();
            let text = help(program, &args);
            let offered = options(&text);
            for always in ["--json"].into_iter().chain(quiet.then_some("--quiet")) {
                if !offered.iter().any(|o| o[0] == always) {
                    problems.push(format!("{program} {} takes no {always}", path.join(" ")));
                }
            }
            // A nested command is described inside its group's section (`gen lti`).
            let Some(body) = section(&doc, program, &path[0]) else {
                problems.push(format!("docs/cli.md has no section for `{program} {}`", path[0]));
                continue;
            };
            if path.len() > 1 && !names(body, &path[1]) {
                problems.push(format!("the `{program} {}` section does not describe `{}`", path[0], path[1]));
            }
            for option in offered.iter().filter(|o| !EVERYWHERE.contains(&o[0].as_str())) {
                if !option.iter().any(|name| names(body, name)) {
                    problems.push(format!(
                        "`{program} {}` takes {}, which its section does not name",
                        path.join(" "),
                        option[0]
                    ));
                }
            }
        }
        // Every documented command exists.
        let prefix = format!("`{program} ");
        for heading in doc.lines().filter(|l| l.starts_with("## ") || l.starts_with("### ")) {
            for piece in heading.split(&prefix).skip(1) {
                let command = piece.split([' ', '`', '|']).next().unwrap_or("");
                if command.chars().next().is_some_and(|c| c.is_ascii_lowercase())
                    && !run(program, &[command, "--help"]).status.success()
                {
                    problems
                        .push(format!("docs/cli.md describes `{program} {command}`, which {program} does not have"));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
