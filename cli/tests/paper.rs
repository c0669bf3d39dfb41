//! `gearphase paper --quick`: every figure, its data and the report appear, and the report
//! names and judges every claim.

use std::process::Command;

#[test]
fn quick_paper_writes_everything() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let o = Command::new(env!("CARGO_BIN_EXE_gearphase"))
        .args([
            "paper",
            "--quick",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut figures: Vec<String> = (6..=17).map(|n| format!("fig{n:02}")).collect();
    figures.extend(
        [
            "waterfall-normal",
            "waterfall-phasing",
            "claim11-offsets",
            "damping-basis",
        ]
        .map(String::from),
    );
    for f in &figures {
        for ext in ["png", "svg", "csv", "json"] {
            let p = out.join(format!("{f}.{ext}"));
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(len > 100, "{} missing or empty", p.display());
        }
    }
    for f in [
        "fig11-spectrum.csv",
        "fig12-spectrum.csv",
        "report.md",
        "report.html",
        "claims.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let png = std::fs::read(out.join("fig06.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(out.join("fig06.svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("input speed (rpm)"),
        "axis label missing"
    );

    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for n in 1..=11 {
        assert!(
            md.contains(&format!("### Claim {n}: ")),
            "report.md lacks claim {n}"
        );
    }
    for c in gearphase::paper::claim_texts() {
        assert!(md.contains(c), "report.md lacks the claim text {c}");
    }
    assert!(html.contains("<table>") && html.contains("fig06.png"));
    let claims: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("claims.json")).unwrap()).unwrap();
    let list = claims["claims"].as_array().unwrap();
    assert_eq!(list.len(), 11);
    // Every verdict is also computed with the other integrator, side by side.
    assert_eq!(claims["solver"], "RK5");
    assert_eq!(claims["cross_check"]["solver"], "exact");
    assert_eq!(
        claims["cross_check"]["claims"].as_array().unwrap().len(),
        11
    );
    assert!(md.contains("verdict (RK5)") && md.contains("verdict (exact)"));
    assert!(md.contains("With the exact solver:"));
    for c in list {
        let v = c["verdict"].as_str().unwrap();
        assert!(["reproduced", "partly", "not-reproduced", "not-evaluated"].contains(&v));
    }
    // The figure CSVs carry the documented sweep columns, tagged by curve.
    let csv = std::fs::read_to_string(out.join("fig06.csv")).unwrap();
    assert!(csv.starts_with("curve,direction,rpm,rdte_m,odte_m,"));
    assert!(csv.contains("\nnormal-cr1.75,up,500.0,") && csv.contains("\nphasing-cr1.75,down,"));
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(stdout.contains("reproduced") && stdout.contains("report.html"));
}
