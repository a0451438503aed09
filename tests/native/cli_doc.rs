//! docs/cli.md against the program: every command's `--help` stands there
//! word for word, in that command's section, so the reference cannot drift
//! from what `lise` accepts. After changing a flag or its doc comment:
//! `LISE_WRITE_DOCS=1 cargo test --test native cli_doc` rewrites the help
//! blocks and keeps the prose around them.

use crate::common::{lise, ok};

const DOC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/cli.md");
const FENCE: &str = "```text\n";

fn help(command: Option<&str>) -> String {
    let args: Vec<&str> = command.into_iter().chain(["--help"]).collect();
    ok(lise(&args), &format!("lise {args:?}"))
}

/// The subcommands that `lise --help` lists, `help` left out.
fn commands(top: &str) -> Vec<String> {
    top.lines()
        .skip_while(|l| *l != "Commands:")
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| *name != "help")
        .map(str::to_owned)
        .collect()
}

fn heading(command: Option<&str>) -> String {
    match command {
        Some(c) => format!("## `lise {c}`"),
        None => "## `lise`".to_owned(),
    }
}

/// Where the first help block of `heading`'s section starts and ends (the
/// text between the fences), if the section and its block are there.
fn block_span(doc: &str, heading: &str) -> Option<(usize, usize)> {
    let section = doc.lines().scan(0, |at, line| {
        let start = *at;
        *at += line.len() + 1;
        Some((start, line))
    });
    let start = section.filter(|(_, line)| *line == heading).map(|(start, _)| start + heading.len()).next()?;
    let end_of_section = doc[start..].find("\n## ").map_or(doc.len(), |i| start + i);
    let open = start + doc[start..end_of_section].find(FENCE)? + FENCE.len();
    let close = open + doc[open..end_of_section].find("```")?;
    Some((open, close))
}

/// `doc` with `heading`'s help block set to `text`; a new section at the end
/// for a command the file does not have yet.
fn with_block(doc: &str, heading: &str, text: &str) -> String {
    match block_span(doc, heading) {
        Some((open, close)) => format!("{}{text}{}", &doc[..open], &doc[close..]),
        None => format!("{}\n{heading}\n\n{FENCE}{text}```\n", doc.trim_end_matches('\n').to_owned() + "\n"),
    }
}

#[test]
fn docs_cli_md_shows_every_commands_help_as_it_is() {
    let top = help(None);
    let mut sections: Vec<(String, String)> = vec![(heading(None), top.clone())];
    for c in commands(&top) {
        sections.push((heading(Some(&c)), help(Some(&c))));
    }
    assert!(sections.len() >= 9, "lise --help lists too few commands:\n{top}");
    if std::env::var_os("LISE_WRITE_DOCS").is_some() {
        let mut doc = std::fs::read_to_string(DOC).unwrap_or_else(|_| "# The `lise` command line\n".into());
        for (h, text) in &sections {
            doc = with_block(&doc, h, text);
        }
        std::fs::write(DOC, doc).unwrap();
    }
    let doc = std::fs::read_to_string(DOC).expect("docs/cli.md is there");
    for (h, text) in &sections {
        let (open, close) = block_span(&doc, h).unwrap_or_else(|| panic!("docs/cli.md has no help block under {h}"));
        assert_eq!(&doc[open..close], text, "docs/cli.md under {h} is not `--help` (rewrite: LISE_WRITE_DOCS=1)");
    }
}

#[test]
fn a_help_block_is_found_and_replaced_in_its_own_section() {
    let doc = "# t\n\n## `lise`\n\n```text\nold top\n```\n\n## `lise a`\n\nProse.\n\n```text\nold a\n```\n";
    let doc = with_block(doc, "## `lise a`", "new a\n");
    assert_eq!(doc, "# t\n\n## `lise`\n\n```text\nold top\n```\n\n## `lise a`\n\nProse.\n\n```text\nnew a\n```\n");
    let doc = with_block(&doc, "## `lise b`", "b\n");
    assert!(doc.ends_with("```\n\n## `lise b`\n\n```text\nb\n```\n"), "{doc}");
    assert_eq!(block_span(&doc, "## `lise c`"), None);
}
