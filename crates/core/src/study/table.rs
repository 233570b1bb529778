//! A sweep's table: one CSV row per case (its number, the parameter values, every output, an `error`
//! column); a shard's part, the same with the sweep's definition on a first `#` line; and the merge of
//! parts, in any order, back into the table the whole sweep writes.

use super::sweep::{CaseRow, Definition, Shard};

/// Header and rows, every cell as it is written.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

const PART_PREFIX: &str = "# keratoplan sweep part ";

impl Table {
    /// The table of `rows` (in case order) of a sweep over `params`.
    pub fn new(params: &[String], rows: &[CaseRow]) -> Self {
        let outputs: Vec<String> = rows
            .iter()
            .find_map(|r| r.outputs.as_ref().ok())
            .map(|o| o.iter().map(|(k, _)| k.clone()).collect())
            .unwrap_or_default();
        let mut header = vec!["case".to_string()];
        header.extend(params.iter().cloned());
        header.extend(outputs.iter().cloned());
        header.push("error".into());
        let rows = rows
            .iter()
            .map(|r| {
                let mut cells = vec![r.case.to_string()];
                cells.extend(r.values.iter().map(|v| v.to_string()));
                match &r.outputs {
                    Ok(o) => {
                        // By name: every outcome has the same fields, but a row is not trusted to be in order.
                        let by_name: std::collections::HashMap<&str, &serde_json::Value> =
                            o.iter().map(|(k, v)| (k.as_str(), v)).collect();
                        cells
                            .extend(outputs.iter().map(|k| by_name.get(k.as_str()).map_or(String::new(), |v| cell(v))));
                        cells.push(String::new());
                    }
                    Err(e) => {
                        cells.extend(outputs.iter().map(|_| String::new()));
                        cells.push(e.clone());
                    }
                }
                cells
            })
            .collect();
        Table { header, rows }
    }

    /// The column named `name`, as numbers (None where empty or not a number).
    pub fn column(&self, name: &str) -> Option<Vec<Option<f64>>> {
        let i = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r.get(i).and_then(|c| c.parse().ok())).collect())
    }

    /// The output columns (neither the case, a parameter nor the error).
    pub fn outputs(&self, params: usize) -> &[String] {
        let end = self.header.len().saturating_sub(1);
        &self.header[(1 + params).min(end)..end]
    }

    /// The CSV text; a shard's part starts with its definition.
    pub fn to_csv(&self, part: Option<(Shard, &Definition)>) -> Result<String, TableError> {
        let mut out = String::new();
        if let Some((shard, definition)) = part {
            let json = serde_json::to_string(definition).map_err(|e| TableError::Write(e.to_string()))?;
            out.push_str(&format!("{PART_PREFIX}{}/{}: {json}\n", shard.k, shard.n));
        }
        let write = |e: csv::Error| TableError::Write(e.to_string());
        let mut w = csv::Writer::from_writer(vec![]);
        w.write_record(&self.header).map_err(write)?;
        for r in &self.rows {
            w.write_record(r).map_err(write)?;
        }
        let bytes = w.into_inner().map_err(|e| TableError::Write(e.to_string()))?;
        out.push_str(&String::from_utf8(bytes).map_err(|e| TableError::Write(e.to_string()))?);
        Ok(out)
    }
}

fn cell(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        other => other.to_string(),
    }
}

/// Why a table cannot be written, or sweep parts cannot be read or merged; `file` names the part.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TableError {
    #[error("the table cannot be written: {0}")]
    Write(String),
    #[error("{file}: not a sweep part (its first line should start with `{}`)", PART_PREFIX.trim())]
    NotAPart { file: String },
    #[error("{file}: line {line}: {why}")]
    Line { file: String, line: usize, why: String },
    #[error("{file}: row {row}: {why}")]
    Row { file: String, row: usize, why: String },
    #[error("no parts to merge")]
    NoParts,
    #[error("{file} is a part of another sweep than {first} (their definitions differ: {differences})")]
    OtherSweep { file: String, first: String, differences: String },
    #[error("{file} is shard {k}/{n}, {first} one of {first_n}")]
    ShardCount { file: String, k: usize, n: usize, first: String, first_n: usize },
    #[error("shard {k}/{n} is given twice: {first} and {file}")]
    ShardTwice { k: usize, n: usize, first: String, file: String },
    #[error("shards missing: {}", missing.join(", "))]
    ShardsMissing { missing: Vec<String> },
    #[error("{file}: its header should start with {expected} and end with error")]
    Header { file: String, expected: String },
    #[error("{file}: its columns differ from the other parts'")]
    Columns { file: String },
    #[error("{file}: `{cell}` is not a case number")]
    CaseNumber { file: String, cell: String },
    #[error("{file}: case {case} does not belong to shard {k}/{n}")]
    CaseShard { file: String, case: usize, k: usize, n: usize },
    #[error("case {0} is in the parts twice")]
    CaseTwice(usize),
}

/// One shard's part as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub shard: Shard,
    pub definition: Definition,
    pub table: Table,
}

/// Read a part; `file` names it in errors.
pub fn read_part(file: &str, text: &str) -> Result<Part, TableError> {
    let line = |line: usize, why: String| TableError::Line { file: file.to_string(), line, why };
    let (first, rest) = text.split_once('\n').unwrap_or((text, ""));
    let Some(head) = first.strip_prefix(PART_PREFIX) else {
        return Err(TableError::NotAPart { file: file.to_string() });
    };
    let (shard, json) = head.split_once(": ").ok_or_else(|| line(1, "no definition after the shard".into()))?;
    let shard = Shard::parse(shard).map_err(|e| line(1, e.to_string()))?;
    let definition: Definition =
        serde_json::from_str(json).map_err(|e| line(1, format!("the sweep's definition: {e}")))?;
    let mut reader = csv::ReaderBuilder::new().has_headers(true).from_reader(rest.as_bytes());
    let header: Vec<String> =
        reader.headers().map_err(|e| line(2, e.to_string()))?.iter().map(str::to_string).collect();
    let mut rows = vec![];
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| TableError::Row { file: file.to_string(), row: i + 1, why: e.to_string() })?;
        rows.push(record.iter().map(str::to_string).collect());
    }
    Ok(Part { shard, definition, table: Table { header, rows } })
}

/// Join the parts of one sweep (any order) into the table the unsharded sweep writes. Refuses parts of
/// different sweeps, of different shard counts, a shard given twice or missing.
pub fn merge(parts: &[(String, Part)]) -> Result<Table, TableError> {
    let Some((first_file, first)) = parts.first() else { return Err(TableError::NoParts) };
    let n = first.shard.n;
    let mut seen = vec![None::<&str>; n];
    for (file, p) in parts {
        if p.definition != first.definition {
            return Err(TableError::OtherSweep {
                file: file.clone(),
                first: first_file.clone(),
                differences: differences(&first.definition, &p.definition),
            });
        }
        if p.shard.n != n {
            return Err(TableError::ShardCount {
                file: file.clone(),
                k: p.shard.k,
                n: p.shard.n,
                first: first_file.clone(),
                first_n: n,
            });
        }
        if let Some(other) = seen[p.shard.k - 1].replace(file) {
            return Err(TableError::ShardTwice { k: p.shard.k, n, first: other.to_string(), file: file.clone() });
        }
    }
    let missing: Vec<String> =
        seen.iter().enumerate().filter(|(_, f)| f.is_none()).map(|(k, _)| format!("{}/{n}", k + 1)).collect();
    if !missing.is_empty() {
        return Err(TableError::ShardsMissing { missing });
    }
    // The output columns: the same in every part that has any (a part whose cases all failed has none).
    let params = first.definition.params.len();
    // The leading columns follow from the definition; a part whose header does not (edited by hand, cut
    // short) is refused rather than read askew.
    let mut header: Vec<String> = vec!["case".to_string()];
    header.extend(first.definition.params.iter().map(|p| p.name.clone()));
    let mut outputs: Option<&[String]> = None;
    for (file, p) in parts {
        let h = &p.table.header;
        if !h.starts_with(&header) || h.last().map(String::as_str) != Some("error") {
            return Err(TableError::Header { file: file.clone(), expected: header.join(",") });
        }
        let o = p.table.outputs(params);
        match outputs {
            Some(seen) if !o.is_empty() && o != seen => {
                return Err(TableError::Columns { file: file.clone() });
            }
            None if !o.is_empty() => outputs = Some(o),
            _ => {}
        }
    }
    header.extend(outputs.unwrap_or_default().iter().cloned());
    header.push("error".into());
    let mut rows = vec![];
    for (file, p) in parts {
        let index: Vec<Option<usize>> = header.iter().map(|h| p.table.header.iter().position(|c| c == h)).collect();
        for r in &p.table.rows {
            let cells: Vec<String> =
                index.iter().map(|i| i.and_then(|i| r.get(i).cloned()).unwrap_or_default()).collect();
            let case: usize =
                cells[0].parse().map_err(|_| TableError::CaseNumber { file: file.clone(), cell: cells[0].clone() })?;
            if !p.shard.holds(case) {
                return Err(TableError::CaseShard { file: file.clone(), case, k: p.shard.k, n });
            }
            rows.push((case, cells));
        }
    }
    rows.sort_by_key(|(c, _)| *c);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(TableError::CaseTwice(w[0].0));
    }
    Ok(Table { header, rows: rows.into_iter().map(|(_, r)| r).collect() })
}

fn differences(a: &Definition, b: &Definition) -> String {
    let mut d = vec![];
    if a.program != b.program {
        d.push(format!("program {} / {}", a.program, b.program));
    }
    if a.patient != b.patient || a.eye != b.eye {
        d.push(format!("patient {} / {}", a.patient, b.patient));
    }
    if a.plan != b.plan {
        d.push("plan".to_string());
    }
    if a.mesh != b.mesh {
        d.push(format!("mesh {} / {}", a.mesh, b.mesh));
    }
    if a.params != b.params {
        d.push("parameters".to_string());
    }
    d.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn definition(mesh: &str) -> Definition {
        Definition {
            program: "keratoplan test".into(),
            patient: "default".into(),
            eye: "default".into(),
            plan: "{}".into(),
            mesh: mesh.into(),
            params: vec![super::super::sweep::ParamSpec { name: "iop_mmhg".into(), values: vec![10.0, 20.0, 30.0] }],
        }
    }

    fn row(case: usize, ok: bool) -> CaseRow {
        let v = serde_json::Value::from(case as f64 * 0.5);
        CaseRow {
            case,
            values: vec![10.0 * (case + 1) as f64],
            outputs: if ok {
                Ok(vec![("a.b".into(), v), ("c".into(), serde_json::Value::Null)])
            } else {
                Err("bad, \"quoted\"\nline".into())
            },
        }
    }

    #[test]
    fn parts_merge_in_any_order_into_the_whole_table_and_others_are_refused() {
        let params = vec!["iop_mmhg".to_string()];
        let whole = Table::new(&params, &[row(0, true), row(1, false), row(2, true)]);
        let part = |k: usize, rows: Vec<CaseRow>, def: &Definition| {
            let text = Table::new(&params, &rows).to_csv(Some((Shard { k, n: 2 }, def))).unwrap();
            (format!("part{k}.csv"), read_part("p", &text).unwrap())
        };
        let d = definition("preview");
        let (p1, p2) = (part(1, vec![row(0, true), row(2, true)], &d), part(2, vec![row(1, false)], &d));
        assert_eq!(merge(&[p2.clone(), p1.clone()]).unwrap(), whole, "parts in reverse order");
        assert_eq!(merge(&[p1.clone(), p2.clone()]).unwrap().to_csv(None).unwrap(), whole.to_csv(None).unwrap());
        let other = part(2, vec![row(1, false)], &definition("standard"));
        assert!(merge(&[p1.clone(), other]).unwrap_err().to_string().contains("another sweep"));
        assert!(merge(std::slice::from_ref(&p1)).unwrap_err().to_string().contains("shards missing: 2/2"));
        let (name, mut cut) = p2.clone();
        cut.table.header.truncate(1);
        assert!(
            merge(&[p1.clone(), (name, cut)])
                .unwrap_err()
                .to_string()
                .contains("its header should start with case,iop_mmhg")
        );
        assert!(merge(&[p1.clone(), p1]).unwrap_err().to_string().contains("given twice"));
        assert!(read_part("x.csv", "case,error\n").unwrap_err().to_string().contains("not a sweep part"));
    }
}
