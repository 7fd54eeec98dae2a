//! The validation section's patch slide (issue 20, item 2): the slide's rows are the
//! model's own natural frequencies with the patch moved, f1 falls as the patch
//! moves its mass toward the free end, and the report's sentence carries the
//! numbers of `validation/slide.csv` (computed at report time, not typed in).

use acld::core::{scenarios, Layout, Model};
use acld::report::{self, ReproduceOptions, Sections};
use acld::sensitivity as sens;

/// Each row against the model built directly from the scenario with the patch's
/// `start`/`end` edited (not through `with_patch_extents`), to 1e-12.
#[test]
fn slide_rows_are_the_models_frequencies_with_the_patch_moved() {
    let s = scenarios::builtin("validation").unwrap();
    let length = s.patches[0].end - s.patches[0].start;
    let starts = report::sensitivity::slide_starts(s.patches[0].start, length);
    assert_eq!(starts.first(), Some(&0.0));
    assert!((starts.last().unwrap() - (1.0 - length)).abs() < 1e-9);
    assert!(starts.iter().any(|x| (x - 0.3).abs() < 1e-12));
    let rows = sens::slide(&s, &starts).unwrap();
    assert_eq!(rows.len(), starts.len());
    for r in rows.iter().step_by(15).chain(rows.last()) {
        let mut moved = s.clone();
        moved.patches[0].start = r.start_xi;
        moved.patches[0].end = r.end_xi;
        let model = Model::new(&Layout::new(moved).unwrap()).unwrap();
        let f = model.natural_frequencies(2).unwrap();
        assert!((r.end_xi - r.start_xi - length).abs() < 1e-11);
        assert!(
            (r.f1_hz / f[0].freq_hz - 1.0).abs() < 1e-12
                && (r.f2_hz / f[1].freq_hz - 1.0).abs() < 1e-12,
            "start {}: {} / {} vs {} / {}",
            r.start_xi,
            r.f1_hz,
            r.f2_hz,
            f[0].freq_hz,
            f[1].freq_hz
        );
    }
    // The patch stiffens least and loads most as it moves out: f1 falls throughout.
    for w in rows.windows(2) {
        assert!(
            w[1].f1_hz < w[0].f1_hz,
            "f1 rises at start {}",
            w[1].start_xi
        );
    }
}

fn cell(line: &str, k: usize) -> f64 {
    line.split(',').nth(k).unwrap().parse().unwrap()
}

/// `reproduce` writes the slide and embeds it in the validation section, whose
/// sentence has the CSV's numbers at xi 0-0.4 and 0.3-0.7 and the paper's model.
#[test]
fn report_sentence_has_the_slide_numbers() {
    let out = std::env::temp_dir().join(format!("acld-slide-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let done = report::reproduce(&ReproduceOptions {
        out_dir: out.clone(),
        step_hz: 50.0,
        sections: Sections::NONE,
        ..Default::default()
    })
    .unwrap();
    for f in ["validation/slide.csv", "validation/slide.svg"] {
        assert!(done.files.contains(&out.join(f)), "{f} not reported");
    }
    let csv = std::fs::read_to_string(out.join("validation/slide.csv")).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some("start xi [-],end xi [-],f1 [Hz],f2 [Hz]")
    );
    let row = |start: f64| {
        let l = csv
            .lines()
            .skip(1)
            .find(|l| (cell(l, 0) - start).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no row at {start}"));
        (cell(l, 2), cell(l, 3))
    };
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let at = md.find("## Validation").expect("validation section");
    let section = &md[at..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |e| e + 3)];
    assert!(section.contains("](validation/slide.svg)"), "{section}");
    let (a1, a2) = row(0.0);
    let (b1, b2) = row(0.3);
    for want in [
        format!("patch at xi 0-0.4) gives {a1:.2} / {a2:.2} Hz"),
        "paper's model 25.25 / 151 Hz".to_string(),
        format!(
            "patch at xi 0.3-0.7 gives {b1:.2} / {b2:.2} Hz, within {:.1}% / {:.1}%",
            100.0 * (b1 / 25.25 - 1.0).abs(),
            100.0 * (b2 / 151.0 - 1.0).abs()
        ),
    ] {
        assert!(section.contains(&want), "missing `{want}` in:\n{section}");
    }
    // The slide's nominal row is the summary's validation frequency.
    let v = done.summary.validation.as_ref().unwrap();
    assert!((a1 - v.acld_hz[0]).abs() < 0.006 && (a2 - v.acld_hz[1]).abs() < 0.006);
    let svg = std::fs::read_to_string(out.join("validation/slide.svg")).unwrap();
    assert!(svg.contains("25.25") && svg.contains("151"));
    let _ = std::fs::remove_dir_all(&out);
}
