//! The parameter table of docs/MODEL.md against the parts' declarations: one row per declared
//! field and no other, each with the declared unit and provenance (the defaults are checked
//! against `clutch-sim params` by docs/check_model_doc.py).

use env_core::Params;

const MODEL: &str = include_str!("../../docs/MODEL.md");

/// `-` and `–` both write "no unit" / "a setting".
fn normal(s: &str) -> String {
    s.replace('–', "-").replace('\\', "")
}

#[test]
fn every_declared_parameter_has_its_row_with_its_unit_and_provenance() {
    let table = &MODEL
        [MODEL.find("<!-- params:begin -->").unwrap()..MODEL.find("<!-- params:end -->").unwrap()];
    let mut rows = Vec::new();
    for line in table.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.trim_matches('|').split(" | ").map(str::trim).collect();
        let name = |c: &str| c.trim_matches('`').to_string();
        rows.push((
            name(cells[0]),
            name(cells[1]),
            normal(cells[3]),
            normal(cells[5]),
        ));
    }
    let mut problems = Vec::new();
    let mut declared = 0;
    for (section, fields) in Params::sections() {
        for f in fields {
            declared += 1;
            let found: Vec<_> = rows
                .iter()
                .filter(|r| r.0 == section && r.1 == f.name)
                .collect();
            match found.as_slice() {
                [(_, _, unit, provenance)] => {
                    if *unit != normal(&f.unit()) {
                        problems.push(format!(
                            "{section}.{}: unit {unit} in MODEL.md, {} declared",
                            f.name,
                            f.unit()
                        ));
                    }
                    if *provenance != normal(f.provenance) {
                        problems.push(format!(
                            "{section}.{}: provenance {provenance} in MODEL.md, {} declared",
                            f.name, f.provenance
                        ));
                    }
                }
                other => problems.push(format!(
                    "{section}.{}: {} rows in MODEL.md",
                    f.name,
                    other.len()
                )),
            }
        }
    }
    if rows.len() != declared {
        problems.push(format!(
            "{} rows in MODEL.md, {declared} declared fields",
            rows.len()
        ));
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
