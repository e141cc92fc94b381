//! The shipped JSON Schema of the crossing report is the one its types derive, and reports of
//! every layout this program knows read (an unversioned one written before `schema_version`
//! existed, by the program of that time); a newer one is refused by name.

use super::*;

/// The schema the types derive, as the shipped file holds it.
fn derived() -> String {
    let schema = schemars::schema_for!(CrossingReport);
    let mut text = serde_json::to_string_pretty(&schema).expect("a schema is JSON");
    text.push('\n');
    text
}

#[test]
fn the_shipped_schema_is_the_one_the_types_derive() {
    let want = derived();
    if std::env::var_os("DRIVEBY_WRITE_SCHEMAS").is_some() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/schemas/crossing-report.schema.json"
        );
        std::fs::write(path, &want).expect("schema written");
        return;
    }
    assert!(
        SCHEMA == want,
        "{SCHEMA_FILE} differs from what the report types derive; rerun this test with \
         DRIVEBY_WRITE_SCHEMAS=1 to rewrite it, and review the diff. Derived:\n{want}"
    );
    let v: serde_json::Value = serde_json::from_str(SCHEMA).expect("the schema is JSON");
    assert_eq!(
        v["$schema"], "https://json-schema.org/draft/2020-12/schema",
        "draft 2020-12, which python jsonschema checks"
    );
    let props = v["properties"].as_object().expect("properties");
    assert!(props.contains_key("schema_version"));
    let required: Vec<&str> = v["required"]
        .as_array()
        .expect("required")
        .iter()
        .filter_map(|r| r.as_str())
        .collect();
    assert!(
        !required.contains(&"schema_version"),
        "old reports lack it: {required:?}"
    );
    assert!(required.contains(&"bridge_id") && required.contains(&"quality"));
}

const UNVERSIONED: &str = include_str!("../../tests/data/crossing-report-unversioned.json");

#[test]
fn a_report_written_before_the_version_existed_reads_as_version_1() {
    let r = CrossingReport::from_json(UNVERSIONED, "old.json").expect("old report reads");
    assert_eq!(r.schema_version, 1);
    assert_eq!(r.bridge_id, "demo-15m");
    assert_eq!(r.outcome, Outcome::Complete);
    let d = r.damping.expect("the old report has its damping indicator");
    assert_eq!(d.kind, IndicatorKind::ExcitationNorm);
    // Written again, it carries the version, and reads back equal.
    let text = r.to_json().expect("writes");
    assert!(text.starts_with("{\"schema_version\":1,"), "{text}");
    assert_eq!(CrossingReport::from_json(&text, "new.json"), Ok(r));
}

#[test]
fn a_newer_report_is_refused_naming_its_version_and_origin() {
    let mut v: serde_json::Value = serde_json::from_str(UNVERSIONED).expect("json");
    v["schema_version"] = 2.into();
    let err = CrossingReport::from_json(&v.to_string(), "row 7").expect_err("newer");
    assert_eq!(
        err,
        ReportError::TooNew {
            origin: "row 7".into(),
            found: 2
        }
    );
    // Also when the newer layout does not parse as this one.
    v["outcome"] = "teleported".into();
    let err = CrossingReport::from_json(&v.to_string(), "row 7").expect_err("newer");
    assert!(matches!(err, ReportError::TooNew { found: 2, .. }), "{err}");
    assert!(err.to_string().contains("row 7"), "{err}");
}

#[test]
fn a_broken_report_names_its_origin_and_the_field() {
    let mut v: serde_json::Value = serde_json::from_str(UNVERSIONED).expect("json");
    v.as_object_mut().expect("object").remove("quality");
    let err = CrossingReport::from_json(&v.to_string(), "report.json").expect_err("no quality");
    let text = err.to_string();
    assert!(text.starts_with("report.json: "), "{text}");
    assert!(text.contains("quality"), "{text}");
}

#[test]
fn outcome_and_indicator_names_are_their_json_names() {
    use Outcome::*;
    for o in [
        Complete, Stopped, Reversed, TurnedOff, DataGap, Ended, JoinedLate,
    ] {
        assert_eq!(serde_json::to_value(o).expect("json"), o.name());
    }
    for k in [IndicatorKind::ExcitationNorm, IndicatorKind::PaperPeak] {
        assert_eq!(serde_json::to_value(k).expect("json"), k.name());
    }
}
