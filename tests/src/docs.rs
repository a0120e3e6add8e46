//! The documentation check: every relative link in the repository's Markdown files resolves,
//! and every repository path a document names in code resolves.
//!
//! What is checked, in every `*.md` file of the repository (ignored and hidden folders other
//! than `.ci` are skipped; the ignore list is the root `.gitignore`):
//!
//! * **Links.** `[text](target)`, `![alt](target)`, reference definitions `[label]: target` and
//!   HTML `src="target"` / `href="target"` outside code. A target with a scheme (`https:`,
//!   `mailto:`) is not followed; any other is a path relative to the document and must exist.
//!   A `#fragment` on a Markdown target (or alone, for the document itself) must be the anchor
//!   of one of its headings, as GitHub derives anchors from heading text.
//! * **Paths in code.** Every word of an inline code span or fenced code block that contains a
//!   `/` and starts with one of the repository's top-level folders (`renderer/...`,
//!   `scenes/...`) names a file or folder, relative to the repository root, that must exist.
//!   A word with a placeholder (a component with `*`, `?`, `<`, `{`, `$` or `…`, or a name in
//!   capitals without an extension such as `TARGET`) is checked up to the folder before it.
//!   Quotes and punctuation around a word, and a `:LINE` after it, are not part of the path; a
//!   path into an ignored or hidden folder is not checked.
//! * **Cargo commands in code.** On a line of code that runs `cargo`, the package of `-p` /
//!   `--package` must be a member of the workspace, and the target of `--bin`, `--bench` and
//!   `--test` one of that package's (of any member's, without `-p`), as Cargo finds them: the
//!   `[[bin]]`, `[[bench]]`, `[[test]]` tables of its manifest and `src/main.rs`,
//!   `src/bin/*.rs`, `benches/*.rs`, `tests/*.rs`.

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// One thing in one document that does not resolve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// The document, relative to the repository root.
    pub file: PathBuf,
    /// 1-based line of the document.
    pub line: usize,
    /// What does not resolve.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file.display(), self.line, self.message)
    }
}

/// Checks every Markdown file under `root` (the repository root) and returns every problem
/// found, in file and line order; an error only when a folder or document cannot be read.
pub fn check_docs(root: &Path) -> io::Result<Vec<Problem>> {
    let ignore = Ignore::read(root)?;
    let top_level: HashSet<String> = fs::read_dir(root)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name != ".git" && !ignore.skips(Path::new(name)))
        .collect();
    let packages = Workspace::read(root)?;
    let mut documents = Vec::new();
    collect_markdown(root, Path::new(""), &ignore, &mut documents)?;
    documents.sort();
    let mut anchors: HashMap<PathBuf, HashSet<String>> = HashMap::new();
    let mut problems = Vec::new();
    for doc in &documents {
        let text = fs::read_to_string(root.join(doc))
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", doc.display())))?;
        let context = Context {
            root,
            ignore: &ignore,
            top_level: &top_level,
            packages: &packages,
        };
        check_document(&context, doc, &text, &mut anchors, &mut problems)?;
    }
    problems.sort_by(|a, b| (&a.file, a.line).cmp(&(&b.file, b.line)));
    Ok(problems)
}

/// The root `.gitignore`'s entries: paths anchored at the root, and names ignored anywhere.
struct Ignore {
    anchored: Vec<PathBuf>,
    names: Vec<String>,
}

impl Ignore {
    fn read(root: &Path) -> io::Result<Ignore> {
        let text = match fs::read_to_string(root.join(".gitignore")) {
            Ok(text) => text,
            Err(e) if e.kind() == io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(e),
        };
        let mut ignore = Ignore {
            anchored: Vec::new(),
            names: Vec::new(),
        };
        for line in text.lines().map(str::trim) {
            if line.is_empty() || line.starts_with('#') || line.starts_with('!') {
                continue;
            }
            let entry = line.trim_end_matches('/');
            if entry.starts_with('/') || entry.contains('/') {
                ignore
                    .anchored
                    .push(PathBuf::from(entry.trim_start_matches('/')));
            } else {
                ignore.names.push(entry.to_string());
            }
        }
        Ok(ignore)
    }

    /// Whether `rel` (relative to the root) is ignored or hidden (hidden folders other than
    /// `.ci` hold tools' state, not the project's documents).
    fn skips(&self, rel: &Path) -> bool {
        let name = rel
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default();
        (name.starts_with('.') && name != ".ci")
            || self.names.iter().any(|n| *n == name)
            || self.anchored.iter().any(|a| a == rel)
    }
}

fn collect_markdown(
    root: &Path,
    rel: &Path,
    ignore: &Ignore,
    out: &mut Vec<PathBuf>,
) -> io::Result<()> {
    let dir = root.join(rel);
    let entries = fs::read_dir(&dir)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
    for entry in entries {
        let entry = entry?;
        let child = rel.join(entry.file_name());
        if ignore.skips(&child) {
            continue;
        }
        let kind = entry.file_type()?;
        if kind.is_dir() {
            collect_markdown(root, &child, ignore, out)?;
        } else if child
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("md"))
        {
            out.push(child);
        }
    }
    Ok(())
}

/// A document's lines split into prose (code spans blanked) and code (fenced blocks and the
/// contents of code spans), each with its line number.
struct Parsed<'a> {
    prose: Vec<(usize, String)>,
    code: Vec<(usize, &'a str)>,
    headings: Vec<String>,
}

fn parse(text: &str) -> Parsed<'_> {
    let mut parsed = Parsed {
        prose: Vec::new(),
        code: Vec::new(),
        headings: Vec::new(),
    };
    let mut fence: Option<String> = None;
    for (i, line) in text.lines().enumerate() {
        let number = i + 1;
        let trimmed = line.trim_start();
        if let Some(open) = &fence {
            if trimmed.starts_with(open.as_str())
                && trimmed.trim_start_matches('`').trim().is_empty()
            {
                fence = None;
            } else {
                parsed.code.push((number, line));
            }
            continue;
        }
        if trimmed.starts_with("```") {
            let ticks = trimmed.len() - trimmed.trim_start_matches('`').len();
            fence = Some("`".repeat(ticks));
            continue;
        }
        let mut prose = String::with_capacity(line.len());
        let mut rest = line;
        while let Some(start) = rest.find('`') {
            let ticks = rest[start..].len() - rest[start..].trim_start_matches('`').len();
            let delimiter = &rest[start..start + ticks];
            let after = &rest[start + ticks..];
            match after.find(delimiter) {
                Some(end) => {
                    prose.push_str(&rest[..start]);
                    prose.push(' ');
                    parsed.code.push((number, &after[..end]));
                    rest = &after[end + ticks..];
                }
                None => {
                    prose.push_str(&rest[..start + ticks]);
                    rest = after;
                }
            }
        }
        prose.push_str(rest);
        if trimmed.starts_with('#') {
            let level = trimmed.len() - trimmed.trim_start_matches('#').len();
            if level <= 6 && trimmed[level..].starts_with(' ') {
                parsed.headings.push(line.trim_start()[level..].to_string());
            }
        }
        parsed.prose.push((number, prose));
    }
    parsed
}

/// GitHub's anchor of a heading: its text without markup, lower-cased, with every character
/// other than letters, digits, `-` and `_` removed and spaces turned into `-`.
pub fn heading_anchor(heading: &str) -> String {
    let text = heading.trim().trim_end_matches('#').trim_end();
    let mut plain = String::with_capacity(text.len());
    let mut rest = text;
    // Links keep their text: `[text](url)` → `text`.
    while let Some(open) = rest.find('[') {
        plain.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        match after.find("](").and_then(|mid| {
            after[mid + 2..]
                .find(')')
                .map(|close| (mid, mid + 2 + close))
        }) {
            Some((mid, close)) => {
                plain.push_str(&after[..mid]);
                rest = &after[close + 1..];
            }
            None => {
                plain.push('[');
                rest = after;
            }
        }
    }
    plain.push_str(rest);
    plain
        .chars()
        .flat_map(char::to_lowercase)
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

/// The anchors of a document's headings, with GitHub's `-1`, `-2`, … for repeated ones.
fn anchors_of(headings: &[String]) -> HashSet<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut anchors = HashSet::new();
    for heading in headings {
        let base = heading_anchor(heading);
        let count = seen.entry(base.clone()).or_insert(0);
        let anchor = if *count == 0 {
            base.clone()
        } else {
            format!("{base}-{count}")
        };
        *count += 1;
        anchors.insert(anchor);
    }
    anchors
}

/// The link targets of one line of prose.
fn link_targets(line: &str) -> Vec<String> {
    let mut targets = Vec::new();
    let mut rest = line;
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        let Some(close) = after.find(')') else { break };
        let inside = after[..close].trim();
        let target = inside
            .strip_prefix('<')
            .and_then(|t| t.split_once('>').map(|(t, _)| t))
            .unwrap_or_else(|| inside.split_whitespace().next().unwrap_or(""));
        targets.push(target.to_string());
        rest = &after[close + 1..];
    }
    let trimmed = line.trim_start();
    if trimmed.starts_with('[')
        && let Some((label, target)) = trimmed[1..].split_once("]:")
        && !label.is_empty()
        && let Some(target) = target.split_whitespace().next()
    {
        targets.push(target.trim_matches(|c| c == '<' || c == '>').to_string());
    }
    for attribute in ["src=\"", "href=\""] {
        let mut rest = line;
        while let Some(at) = rest.find(attribute) {
            let after = &rest[at + attribute.len()..];
            let Some(close) = after.find('"') else { break };
            targets.push(after[..close].to_string());
            rest = &after[close + 1..];
        }
    }
    targets
}

fn has_scheme(target: &str) -> bool {
    match target.split_once(':') {
        Some((scheme, _)) => {
            !scheme.is_empty()
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "+.-".contains(c))
                && scheme
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_alphabetic())
        }
        None => false,
    }
}

/// Lexically normalises `base/rel` (`.` and `..` removed); `None` when it leaves the root.
fn join_normalised(base: &Path, rel: &str) -> Option<PathBuf> {
    let mut parts: Vec<String> = base
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    for part in rel.split('/') {
        match part {
            "" | "." => {}
            ".." => {
                parts.pop()?;
            }
            _ => parts.push(part.to_string()),
        }
    }
    Some(parts.iter().collect())
}

/// What every document is checked against.
struct Context<'a> {
    root: &'a Path,
    ignore: &'a Ignore,
    top_level: &'a HashSet<String>,
    packages: &'a Workspace,
}

/// The targets Cargo can build or run in one package.
#[derive(Debug, Default)]
struct Targets {
    bins: HashSet<String>,
    benches: HashSet<String>,
    tests: HashSet<String>,
}

impl Targets {
    /// The targets a Cargo flag (`--bin`, `--bench`, `--test`) selects among.
    fn of_kind(&self, flag: &str) -> &HashSet<String> {
        match flag {
            "--bin" => &self.bins,
            "--bench" => &self.benches,
            _ => &self.tests,
        }
    }
}

/// The workspace's packages by name.
#[derive(Debug, Default)]
struct Workspace {
    packages: HashMap<String, Targets>,
}

impl Workspace {
    /// Reads the root manifest's `workspace.members` (or the root package alone) and each
    /// member's targets.
    fn read(root: &Path) -> io::Result<Workspace> {
        let mut workspace = Workspace::default();
        let manifest = match read_manifest(&root.join("Cargo.toml"))? {
            Some(manifest) => manifest,
            None => return Ok(workspace),
        };
        let mut members: Vec<PathBuf> = manifest
            .get("workspace")
            .and_then(|w| w.get("members"))
            .and_then(|m| m.as_array())
            .map(|m| {
                m.iter()
                    .filter_map(|v| v.as_str())
                    .map(PathBuf::from)
                    .collect()
            })
            .unwrap_or_default();
        if manifest.get("package").is_some() {
            members.push(PathBuf::new());
        }
        for member in members {
            let dir = root.join(&member);
            let Some(manifest) = read_manifest(&dir.join("Cargo.toml"))? else {
                continue;
            };
            let Some(name) = manifest
                .get("package")
                .and_then(|p| p.get("name"))
                .and_then(|n| n.as_str())
            else {
                continue;
            };
            let mut targets = Targets::default();
            let declared = |table: &str| -> Vec<String> {
                manifest
                    .get(table)
                    .and_then(|t| t.as_array())
                    .map(|t| {
                        t.iter()
                            .filter_map(|t| t.get("name").and_then(|n| n.as_str()))
                            .map(str::to_string)
                            .collect()
                    })
                    .unwrap_or_default()
            };
            targets.bins.extend(declared("bin"));
            targets.benches.extend(declared("bench"));
            targets.tests.extend(declared("test"));
            if dir.join("src/main.rs").is_file() {
                targets.bins.insert(name.to_string());
            }
            targets.bins.extend(rust_files(&dir.join("src/bin"))?);
            targets.benches.extend(rust_files(&dir.join("benches"))?);
            targets.tests.extend(rust_files(&dir.join("tests"))?);
            workspace.packages.insert(name.to_string(), targets);
        }
        Ok(workspace)
    }

    /// What is wrong with a `cargo` command line of a document, if anything.
    fn check_command(&self, line: &str) -> Vec<String> {
        let words: Vec<&str> = line.split_whitespace().collect();
        if !words.contains(&"cargo") || self.packages.is_empty() {
            return Vec::new();
        }
        // `--flag value` or `--flag=value`.
        let value = |flags: &[&str]| -> Option<&str> {
            words.iter().enumerate().find_map(|(i, word)| {
                flags.iter().find_map(|flag| {
                    if word == flag {
                        words.get(i + 1).copied()
                    } else {
                        word.strip_prefix(flag)?.strip_prefix('=')
                    }
                })
            })
        };
        let mut problems = Vec::new();
        let package = value(&["-p", "--package"]);
        let candidates: Vec<&Targets> = match package {
            Some(name) => match self.packages.get(name) {
                Some(targets) => vec![targets],
                None => {
                    problems.push(format!(
                        "`cargo` command: no package `{name}` in the workspace"
                    ));
                    return problems;
                }
            },
            None => self.packages.values().collect(),
        };
        for flag in ["--bin", "--bench", "--test"] {
            if let Some(target) = value(&[flag])
                && !candidates.iter().any(|t| t.of_kind(flag).contains(target))
            {
                let place =
                    package.map_or("the workspace".to_string(), |p| format!("package `{p}`"));
                problems.push(format!("`cargo` command: {place} has no `{flag} {target}`"));
            }
        }
        problems
    }
}

fn read_manifest(path: &Path) -> io::Result<Option<toml::Table>> {
    let text = match fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io::Error::new(e.kind(), format!("{}: {e}", path.display()))),
    };
    text.parse::<toml::Table>().map(Some).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: {e}", path.display()),
        )
    })
}

/// The stems of the `.rs` files directly in `dir` (none when it does not exist).
fn rust_files(dir: &Path) -> io::Result<Vec<String>> {
    let entries = match fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e),
    };
    let mut stems = Vec::new();
    for entry in entries {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "rs")
            && let Some(stem) = path.file_stem()
        {
            stems.push(stem.to_string_lossy().into_owned());
        }
    }
    Ok(stems)
}

fn check_document(
    context: &Context<'_>,
    doc: &Path,
    text: &str,
    anchors: &mut HashMap<PathBuf, HashSet<String>>,
    problems: &mut Vec<Problem>,
) -> io::Result<()> {
    let root = context.root;
    let parsed = parse(text);
    anchors
        .entry(doc.to_path_buf())
        .or_insert_with(|| anchors_of(&parsed.headings));
    let doc_dir = doc.parent().unwrap_or(Path::new(""));
    let mut report = |line: usize, message: String| {
        problems.push(Problem {
            file: doc.to_path_buf(),
            line,
            message,
        })
    };

    for (line, prose) in &parsed.prose {
        for target in link_targets(prose) {
            if target.is_empty() || has_scheme(&target) {
                continue;
            }
            let (path, fragment) = match target.split_once('#') {
                Some((path, fragment)) => (path, Some(fragment)),
                None => (target.as_str(), None),
            };
            let path = path.replace("%20", " ");
            let resolved = if path.is_empty() {
                Some(doc.to_path_buf())
            } else {
                join_normalised(doc_dir, &path)
            };
            let Some(resolved) = resolved else {
                report(*line, format!("link `{target}` leaves the repository"));
                continue;
            };
            if !root.join(&resolved).exists() {
                report(
                    *line,
                    format!("link `{target}`: {} does not exist", resolved.display()),
                );
                continue;
            }
            let Some(fragment) = fragment else { continue };
            if !resolved
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("md"))
            {
                continue;
            }
            if !anchors.contains_key(&resolved) {
                let target_text = fs::read_to_string(root.join(&resolved)).map_err(|e| {
                    io::Error::new(e.kind(), format!("{}: {e}", resolved.display()))
                })?;
                anchors.insert(resolved.clone(), anchors_of(&parse(&target_text).headings));
            }
            if !anchors[&resolved].contains(fragment) {
                report(
                    *line,
                    format!(
                        "link `{target}`: {} has no heading with anchor `#{fragment}`",
                        resolved.display()
                    ),
                );
            }
        }
    }

    for (line, code) in &parsed.code {
        for problem in context.packages.check_command(code) {
            report(*line, problem);
        }
        for word in code.split(|c: char| c.is_whitespace() || c == '=' || c == ',') {
            if let Some(missing) = missing_repository_path(context, word) {
                report(*line, format!("path `{word}`: {missing} does not exist"));
            }
        }
    }
    Ok(())
}

/// For a word of code that names a repository path, the part of it that does not exist.
fn missing_repository_path(context: &Context<'_>, word: &str) -> Option<String> {
    let word = word
        .trim_start_matches(|c| "([\"'".contains(c))
        .trim_end_matches(|c| ")]\"'.,;:".contains(c));
    // A `:LINE` (or `:LINE:COL`) after a file is not part of its name.
    let word = match word.split_once(':') {
        Some((path, position))
            if !position.is_empty() && position.chars().all(|c| c.is_ascii_digit() || c == ':') =>
        {
            path
        }
        _ => word,
    };
    let (first, _) = word.split_once('/')?;
    if !context.top_level.contains(first) {
        return None;
    }
    // Checked up to the first component that is a placeholder: one with a wildcard, or a
    // name in capitals without an extension (`DIR`, `TARGET`).
    let components: Vec<&str> = word.trim_end_matches('/').split('/').collect();
    let placeholder = |c: &str| {
        c.contains(|ch| "*?<{$…[".contains(ch))
            || (c.chars().any(|ch| ch.is_ascii_uppercase())
                && c.chars()
                    .all(|ch| ch.is_ascii_uppercase() || ch.is_ascii_digit() || ch == '_'))
    };
    let known = components
        .iter()
        .position(|c| placeholder(c))
        .unwrap_or(components.len());
    if known == 0 {
        return None;
    }
    let checked = components[..known].join("/");
    let path = join_normalised(Path::new(""), &checked)?;
    // Nothing under an ignored path is the repository's (`validation/.venv/...`).
    let mut prefix = PathBuf::new();
    for component in path.components() {
        prefix.push(component);
        if context.ignore.skips(&prefix) {
            return None;
        }
    }
    (!context.root.join(&path).exists()).then(|| path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small repository: `docs/a.md`, `docs/b.md`, `src/lib.rs`, and an ignored `out/`.
    fn repository(a: &str) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        fs::create_dir_all(root.join("docs")).unwrap();
        fs::create_dir_all(root.join("src")).unwrap();
        fs::create_dir_all(root.join("out")).unwrap();
        fs::write(root.join(".gitignore"), "/out\n/src/.cache\n").unwrap();
        fs::write(root.join("src/lib.rs"), "").unwrap();
        fs::create_dir_all(root.join("src/bin")).unwrap();
        fs::create_dir_all(root.join("benches")).unwrap();
        fs::write(root.join("src/bin/tool.rs"), "").unwrap();
        fs::write(root.join("benches/speed.rs"), "").unwrap();
        fs::write(
            root.join("Cargo.toml"),
            "[package]\nname = \"demo\"\n\n[[bench]]\nname = \"speed\"\nharness = false\n",
        )
        .unwrap();
        fs::write(root.join("docs/a.md"), a).unwrap();
        fs::write(
            root.join("docs/b.md"),
            "# B\n\n## §2. Sun and phase angle\n\n## Speed\n\n## Speed\n",
        )
        .unwrap();
        fs::write(root.join("out/notes.md"), "[gone](nowhere.md)\n").unwrap();
        dir
    }

    fn messages(a: &str) -> Vec<String> {
        let dir = repository(a);
        check_docs(dir.path())
            .unwrap()
            .iter()
            .map(|p| p.to_string())
            .collect()
    }

    #[test]
    fn a_tree_whose_links_and_paths_resolve_passes() {
        let doc = "# A\n\nSee [b](b.md), [its Sun](b.md#2-sun-and-phase-angle), \
                   [the second Speed](b.md#speed-1), [here](#a), [the code](../src/lib.rs), \
                   [a site](https://example.org/x.md) and `src/lib.rs`, `src/*.rs`, \
                   `src/lib.rs:12`, `out/anything`, `src/.cache/x`, `other/file.rs`.\n\n\
                   ```sh\ncat src/lib.rs \"src/\"\n[not a link](missing.md)\n\
                   cargo run -p demo --bin tool -- x\ncargo bench --bench speed\n```\n\
                   Code is not a link: `[x](missing.md)`.\n";
        assert_eq!(messages(doc), Vec::<String>::new());
    }

    #[test]
    fn a_broken_link_fails() {
        let problems = messages("# A\n\ntext\n[b](c.md)\n");
        assert_eq!(
            problems,
            ["docs/a.md:4: link `c.md`: docs/c.md does not exist"]
        );
    }

    #[test]
    fn a_broken_image_link_and_a_reference_definition_fail() {
        let problems = messages("![plot](img/plot.png)\n\n[ref]: ../src/main.rs\n");
        assert_eq!(problems.len(), 2, "{problems:?}");
        assert!(problems[0].contains("docs/img/plot.png does not exist"));
        assert!(problems[1].contains("src/main.rs does not exist"));
    }

    #[test]
    fn a_missing_heading_anchor_fails() {
        let problems = messages("[b](b.md#3-reflectance)\n[self](#nothing)\n");
        assert_eq!(problems.len(), 2, "{problems:?}");
        assert!(problems[0].contains("has no heading with anchor `#3-reflectance`"));
        assert!(problems[1].contains("docs/a.md has no heading with anchor `#nothing`"));
    }

    #[test]
    fn a_missing_path_in_code_fails() {
        let problems = messages("Read `src/gone.rs`.\n\n```\nrun src/bin/tool --x\n```\n");
        assert_eq!(
            problems,
            [
                "docs/a.md:1: path `src/gone.rs`: src/gone.rs does not exist",
                "docs/a.md:4: path `src/bin/tool`: src/bin/tool does not exist",
            ]
        );
    }

    #[test]
    fn a_cargo_command_naming_a_missing_package_or_target_fails() {
        let problems = messages(
            "```sh\ncargo run -p demo --bin tools\ncargo test --package=other\n```\n\
             `cargo bench --bench sped` and `cargo test -p demo --test docs`\n",
        );
        assert_eq!(
            problems,
            [
                "docs/a.md:2: `cargo` command: package `demo` has no `--bin tools`",
                "docs/a.md:3: `cargo` command: no package `other` in the workspace",
                "docs/a.md:5: `cargo` command: the workspace has no `--bench sped`",
                "docs/a.md:5: `cargo` command: package `demo` has no `--test docs`",
            ]
        );
    }

    #[test]
    fn a_placeholder_is_checked_up_to_its_folder() {
        let problems =
            messages("`src/*.rs` and `lib/*.rs`, `src/TARGET/x.rs`, `src/nothing/*.rs`\n");
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(problems[0].contains("src/nothing does not exist"));
    }

    #[test]
    fn a_link_out_of_the_repository_fails() {
        let problems = messages("[up](../../elsewhere.md)\n");
        assert_eq!(
            problems,
            ["docs/a.md:1: link `../../elsewhere.md` leaves the repository"]
        );
    }

    #[test]
    fn anchors_follow_github() {
        assert_eq!(
            heading_anchor("§1. Frames and image coordinates"),
            "1-frames-and-image-coordinates"
        );
        assert_eq!(
            heading_anchor("The study: `study run`"),
            "the-study-study-run"
        );
        assert_eq!(
            heading_anchor("Against [Mitsuba 3](https://mitsuba.org)"),
            "against-mitsuba-3"
        );
        assert_eq!(heading_anchor("Sweeps & shards ##"), "sweeps--shards");
    }
}
