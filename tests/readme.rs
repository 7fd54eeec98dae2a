//! README.md's library example, compiled and run: this copy must be the README's
//! block to the letter (the test fails when either changes alone), so the README
//! shows code that builds and runs.

/// The README's block, between the markers, as the README shows it.
#[rustfmt::skip]
fn example() -> Result<(), Box<dyn std::error::Error>> {
    // README BEGIN
    use acld::core::{scenarios, Beam, Boundary, Layout, Patch};
    use acld::evaluate::{Evaluator, EvaluatorOptions};

    let mut scenario = scenarios::builtin("paper-ss")?;
    scenario.beam = Beam::paper(Boundary::SimplySupported);
    scenario.patches = vec![Patch::paper(0.1, 0.3), Patch::paper(0.6, 0.8)];
    let layout = Layout::new(scenario)?; // validates every field
    let evaluator = Evaluator::new(&layout, EvaluatorOptions::default())?;
    let point = evaluator.evaluate(80.0)?;
    let max = point.max().expect("eigen has an answer");
    println!("V = {:?}, eta = {} (passive {})", max.voltages, max.loss_factor,
             point.strategies.passive().loss_factor);
    // README END
    assert_eq!(max.voltages.len(), 2);
    // The maximum over V includes V = 0.
    assert!(max.loss_factor >= point.strategies.passive().loss_factor);
    Ok(())
}

#[test]
fn the_readme_library_example_builds_runs_and_is_the_readmes() {
    example().unwrap();
    let this = include_str!("readme.rs");
    let begin = this.find("// README BEGIN\n").unwrap() + "// README BEGIN\n".len();
    let end = this.find("    // README END").unwrap();
    let copy: Vec<&str> = this[begin..end]
        .lines()
        .map(|l| l.strip_prefix("    ").unwrap_or(l))
        .collect();
    let readme = include_str!("../README.md");
    let start = readme.find("```rust\n").expect("a rust block in README.md") + "```rust\n".len();
    let stop = start + readme[start..].find("```").unwrap();
    let shown: Vec<&str> = readme[start..stop].lines().collect();
    assert_eq!(
        copy, shown,
        "README.md's example and tests/readme.rs differ"
    );
}

/// The table of the paper's claims in `text`, from its header to the blank line.
fn claims_table(text: &str) -> &str {
    let start = text.find("| topic | paper | acld").expect("a claims table");
    let len = text[start..].find("\n\n").expect("the table's end");
    &text[start..start + len]
}

/// README.md's claims table is the one `acld reproduce --out docs/reproduce`
/// wrote into docs/reproduce/report.md (it once lagged a run behind).
#[test]
fn the_readme_claims_table_is_the_reproduced_reports() {
    let readme = include_str!("../README.md");
    let report = include_str!("../docs/reproduce/report.md");
    assert_eq!(claims_table(readme), claims_table(report));
}
