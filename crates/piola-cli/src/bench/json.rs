//! A flat JSON object of numbers and strings, printed on one line.

use std::fmt::Write;

#[derive(Debug, Default)]
pub struct JsonLine {
    fields: Vec<(String, Value)>,
}

#[derive(Debug)]
enum Value {
    Number(f64),
    Integer(i64),
    Text(String),
}

impl JsonLine {
    pub fn number(mut self, key: &str, value: f64) -> Self {
        self.fields.push((key.into(), Value::Number(value)));
        self
    }

    pub fn integer(mut self, key: &str, value: i64) -> Self {
        self.fields.push((key.into(), Value::Integer(value)));
        self
    }

    pub fn text(mut self, key: &str, value: &str) -> Self {
        self.fields.push((key.into(), Value::Text(value.into())));
        self
    }

    /// These fields followed by `other`'s.
    pub fn join(mut self, other: JsonLine) -> Self {
        self.fields.extend(other.fields);
        self
    }

    pub fn to_json(&self) -> String {
        let mut out = String::from("{");
        for (i, (k, v)) in self.fields.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            let _ = write!(out, "\"{k}\":");
            match v {
                // JSON has no NaN or infinity: write null for them.
                Value::Number(x) if !x.is_finite() => out.push_str("null"),
                Value::Number(x) => {
                    let _ = write!(out, "{x:e}");
                }
                Value::Integer(n) => {
                    let _ = write!(out, "{n}");
                }
                Value::Text(s) => {
                    let _ = write!(out, "\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""));
                }
            }
        }
        out.push('}');
        out
    }

    pub fn to_text(&self) -> String {
        self.fields
            .iter()
            .map(|(k, v)| match v {
                Value::Number(x) => format!("{k:>20}: {x:.6e}"),
                Value::Integer(n) => format!("{k:>20}: {n}"),
                Value::Text(s) => format!("{k:>20}: {s}"),
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}
