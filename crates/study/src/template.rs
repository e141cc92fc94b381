//! Fills a report template: fixed prose in a markdown file with `{{name}}` placeholders, every
//! value from the run. A placeholder without a value, or a value without a placeholder, is an
//! error naming it, so prose and numbers cannot drift apart silently.

use std::collections::BTreeMap;

use anyhow::{Result, bail};

/// Replaces every `{{name}}` in `template` by `values[name]`.
pub fn fill(
    template_name: &str,
    template: &str,
    values: &BTreeMap<String, String>,
) -> Result<String> {
    let mut out = String::with_capacity(template.len() * 2);
    let mut used = std::collections::BTreeSet::new();
    let mut rest = template;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let Some(end) = after.find("}}") else {
            bail!("{template_name}: a `{{{{` without its `}}}}`");
        };
        let name = after[..end].trim();
        match values.get(name) {
            Some(v) => out.push_str(v),
            None => bail!("{template_name}: no value for the placeholder `{name}`"),
        }
        used.insert(name.to_string());
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    if let Some(unused) = values.keys().find(|k| !used.contains(*k)) {
        bail!("{template_name}: the value `{unused}` has no placeholder");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn fills_every_placeholder_and_refuses_strays() {
        let t = "a {{x}} b {{ y }} c {{x}}";
        let out = fill("t", t, &values(&[("x", "1"), ("y", "2")])).expect("filled");
        assert_eq!(out, "a 1 b 2 c 1");
        let missing = fill("t", t, &values(&[("x", "1")])).expect_err("y has no value");
        assert!(format!("{missing}").contains("`y`"), "{missing}");
        let stray = fill("t", "{{x}}", &values(&[("x", "1"), ("z", "3")])).expect_err("z unused");
        assert!(format!("{stray}").contains("`z`"), "{stray}");
        assert!(fill("t", "{{x", &values(&[])).is_err());
    }
}
