//! `caustic bench`: its JSON schema and the baseline comparison.

use std::process::Command;

fn caustic(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_caustic"))
        .args(args)
        .output()
        .expect("caustic runs")
}

#[test]
fn bench_json_has_the_schema_and_the_baseline_gives_ratios() {
    let o = caustic(&["bench", "--quick", "--json", "--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(json["schema"], 1);
    assert_eq!(json["threads"], 1);
    let figures = json["figures"].as_array().unwrap();
    let names: Vec<&str> = figures
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    for expected in [
        "bvh/10k/build",
        "bvh/100k/primary",
        "bvh/1M/bounce",
        "bvh/1M/shadow",
        "render/cornell-diffuse/path",
        "render/cornell-spheres/whitted",
        "render/cornell-spheres/photon",
        "photon/cornell-spheres/trace",
        "photon/cornell-spheres/pass",
        "photon/kdtree/build-1M",
        "photon/kdtree/knn-50",
    ] {
        assert!(names.contains(&expected), "{expected} missing: {names:?}");
    }
    for f in figures {
        assert!(f["value"].as_f64().unwrap() > 0.0, "{f}");
        assert!(!f["unit"].as_str().unwrap().is_empty());
        assert!(f["higher_is_better"].is_boolean());
    }

    let path = std::env::temp_dir().join(format!("caustic-bench-{}.json", std::process::id()));
    std::fs::write(&path, &o.stdout).unwrap();
    let o = caustic(&[
        "bench",
        "--quick",
        "--threads",
        "1",
        "--baseline",
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("vs baseline"), "{table}");
    let ratios = table
        .lines()
        .filter(|l| l.trim_end().ends_with('x') && l.contains('.'))
        .count();
    assert_eq!(ratios, names.len(), "every figure gets a ratio:\n{table}");

    std::fs::write(&path, "{ not json").unwrap();
    let o = caustic(&["bench", "--quick", "--baseline", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_file(&path);
}
