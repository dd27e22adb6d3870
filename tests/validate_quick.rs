//! The quick validation suite as a test (it runs in minutes on 2 cores): `vesicle validate --suite quick` must pass every study
//! it runs and write its results file. Measured: 134 s on 2 idle cores, of which 126 s
//! are the composite states (level 3, flat-cap solve, sweep and the v̄* search).

mod common;

use common::cli::{arg, json, number, scratch};

#[test]
fn the_quick_validation_suite_passes() {
    let out = scratch("quick-RESULTS.md");
    let summary = json(&["validate", "--suite", "quick", "-o", arg(&out), "--json"]);
    let cases = summary["cases"].as_array().expect("cases");
    let names: Vec<&str> = cases.iter().filter_map(|c| c["name"].as_str()).collect();
    assert_eq!(
        names,
        [
            "sphere-geometry",
            "quadrature",
            "derivatives",
            "fluid-branches",
            "composite-states"
        ],
        "{summary}"
    );
    for case in cases {
        assert_eq!(case["passed"], true, "{case}");
    }
    assert_eq!(number(&summary, "failed"), 0.0, "{summary}");
    assert_eq!(number(&summary, "passed"), 5.0, "{summary}");
    let text = std::fs::read_to_string(&out).expect("the results file is written");
    assert!(
        text.contains("5 passed, 0 failed"),
        "{}",
        &text[..300.min(text.len())]
    );
    // Every study's verdict line (`**passed**` or `**FAILED**`, cli/validate.rs).
    assert_eq!(text.matches("**passed**").count(), 5);
    assert!(!text.contains("**FAILED**"));
}
