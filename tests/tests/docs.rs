//! The repository's documentation resolves: every relative link in every Markdown file, every
//! repository path and every `cargo` command a document names in code (the rules:
//! [`shapecube_tests::docs`]).

use std::path::Path;

#[test]
fn every_link_and_path_in_the_docs_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate lives in the repository");
    let problems = shapecube_tests::docs::check_docs(root)
        .unwrap_or_else(|e| panic!("cannot read the documents under {}: {e}", root.display()));
    let listing: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
    assert!(
        problems.is_empty(),
        "{} problems in the docs (links, paths, cargo commands):\n{}",
        problems.len(),
        listing.join("\n")
    );
}
