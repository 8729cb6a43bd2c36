//! Observation CSV files: one movement per file, header `t,shoulder,elbow`.
//!
//! `t` is in seconds, `shoulder` and `elbow` are joint angles in radians. Columns may come in
//! any order and extra columns are ignored; blank lines and lines starting with `#` are
//! skipped. Time must increase strictly from sample to sample, every value must be a finite
//! number and the file must hold at least [`MIN_SAMPLES`] samples. Every error names the line
//! (1-based, as an editor shows it) and the column at fault. Reading and writing use the
//! `csv` crate with serde; the validation is ours.

use super::Observation;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Fewest samples accepted: below this a movement cannot be resampled meaningfully.
pub const MIN_SAMPLES: usize = 5;

/// Column names, in the order they are written.
pub const COLUMNS: [&str; 3] = ["t", "shoulder", "elbow"];

/// What is wrong with an observation CSV.
#[derive(Debug, Error)]
pub enum CsvError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    InFile {
        path: PathBuf,
        #[source]
        source: Box<CsvError>,
    },
    #[error("the file is empty: expected a header line `t,shoulder,elbow`")]
    Empty,
    #[error("line {line}: missing header: expected `t,shoulder,elbow`, found `{found}`")]
    MissingHeader { line: usize, found: String },
    #[error("line {line}: header has no column `{column}` (columns found: {found})")]
    MissingColumn {
        line: usize,
        column: &'static str,
        found: String,
    },
    #[error("line {line}: header names column `{column}` twice")]
    DuplicateColumn { line: usize, column: String },
    #[error(
        "line {line}: expected {expected} comma-separated fields as in the header, found {found}"
    )]
    FieldCount {
        line: usize,
        expected: usize,
        found: usize,
    },
    #[error("line {line}, column `{column}`: cannot parse `{text}` as a number")]
    Parse {
        line: usize,
        column: &'static str,
        text: String,
    },
    #[error("line {line}, column `{column}`: value {value} is not finite")]
    NonFinite {
        line: usize,
        column: &'static str,
        value: f64,
    },
    #[error(
        "line {line}, column `t`: time {t} s does not increase (previous sample at line {prev_line} has t = {prev} s)"
    )]
    NonIncreasingTime {
        line: usize,
        t: f64,
        prev_line: usize,
        prev: f64,
    },
    #[error("only {found} samples; at least {min} are needed for one movement")]
    TooFewSamples { found: usize, min: usize },
    #[error("observation has {t} times but {q} joint-angle samples")]
    LengthMismatch { t: usize, q: usize },
}

/// Reads and validates an observation file.
pub fn read_observation(path: &Path) -> Result<Observation, CsvError> {
    let text = std::fs::read_to_string(path).map_err(|source| CsvError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_observation(&text).map_err(|e| CsvError::InFile {
        path: path.to_path_buf(),
        source: Box::new(e),
    })
}

/// One data line, columns matched by name through the header (serde); the text of each
/// field is parsed here so that errors name the line, the column and the text.
#[derive(Debug, Deserialize)]
struct RawRow {
    t: String,
    shoulder: String,
    elbow: String,
}

/// One written line.
#[derive(Debug, Serialize)]
struct Row {
    t: f64,
    shoulder: f64,
    elbow: f64,
}

fn reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes())
}

/// 1-based line of a record, as an editor shows it.
fn line_of(record: &csv::StringRecord) -> usize {
    record.position().map_or(0, |p| p.line() as usize)
}

/// Parses and validates the text of an observation CSV.
pub fn parse_observation(text: &str) -> Result<Observation, CsvError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut rdr = reader(text);
    let header = rdr.headers().map_err(|_| CsvError::Empty)?.clone();
    if header.is_empty() || (header.len() == 1 && header[0].is_empty()) {
        return Err(CsvError::Empty);
    }
    check_header(line_of(&header), &header)?;

    let mut obs = Observation {
        t: Vec::new(),
        q: Vec::new(),
    };
    let mut prev_line = 0;
    let mut record = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line() as usize);
                return Err(CsvError::Parse {
                    line,
                    column: "t",
                    text: e.to_string(),
                });
            }
        }
        let line = line_of(&record);
        if record.len() == 1 && record[0].is_empty() {
            continue; // a line of blanks only
        }
        if record.len() != header.len() {
            return Err(CsvError::FieldCount {
                line,
                expected: header.len(),
                found: record.len(),
            });
        }
        let raw: RawRow = record
            .deserialize(Some(&header))
            .map_err(|e| CsvError::Parse {
                line,
                column: "t",
                text: e.to_string(),
            })?;
        let t = parse_value(line, COLUMNS[0], &raw.t)?;
        let shoulder = parse_value(line, COLUMNS[1], &raw.shoulder)?;
        let elbow = parse_value(line, COLUMNS[2], &raw.elbow)?;
        if let Some(&prev) = obs.t.last() {
            if t <= prev {
                return Err(CsvError::NonIncreasingTime {
                    line,
                    t,
                    prev_line,
                    prev,
                });
            }
        }
        prev_line = line;
        obs.t.push(t);
        obs.q.push([shoulder, elbow]);
    }
    if obs.t.len() < MIN_SAMPLES {
        return Err(CsvError::TooFewSamples {
            found: obs.t.len(),
            min: MIN_SAMPLES,
        });
    }
    Ok(obs)
}

/// Checks that the header names each required column once and is not a data line.
fn check_header(line: usize, header: &csv::StringRecord) -> Result<(), CsvError> {
    let names: Vec<&str> = header.iter().collect();
    if names.iter().any(|n| n.parse::<f64>().is_ok()) {
        return Err(CsvError::MissingHeader {
            line,
            found: names.join(","),
        });
    }
    for (i, name) in names.iter().enumerate() {
        if names[..i].contains(name) {
            return Err(CsvError::DuplicateColumn {
                line,
                column: name.to_string(),
            });
        }
    }
    for column in COLUMNS {
        if !names.contains(&column) {
            return Err(CsvError::MissingColumn {
                line,
                column,
                found: names.join(", "),
            });
        }
    }
    Ok(())
}

fn parse_value(line: usize, column: &'static str, text: &str) -> Result<f64, CsvError> {
    let value: f64 = text.parse().map_err(|_| CsvError::Parse {
        line,
        column,
        text: text.to_string(),
    })?;
    if !value.is_finite() {
        return Err(CsvError::NonFinite {
            line,
            column,
            value,
        });
    }
    Ok(value)
}

/// Formats an observation as CSV text (header and one line per sample, shortest round-trip
/// decimal representation, so reading it back gives the same numbers).
pub fn format_observation(obs: &Observation) -> Result<String, CsvError> {
    let mut out = Vec::with_capacity(48 * (obs.t.len() + 1));
    write_rows(&mut out, obs)?;
    String::from_utf8(out).map_err(|e| CsvError::Write {
        path: PathBuf::new(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })
}

fn write_rows<W: Write>(sink: W, obs: &Observation) -> Result<(), CsvError> {
    if obs.t.len() != obs.q.len() {
        return Err(CsvError::LengthMismatch {
            t: obs.t.len(),
            q: obs.q.len(),
        });
    }
    let io = |e: csv::Error| match e.into_kind() {
        csv::ErrorKind::Io(source) => source,
        other => std::io::Error::other(format!("{other:?}")),
    };
    let fail = |source| CsvError::Write {
        path: PathBuf::new(),
        source,
    };
    let mut w = csv::Writer::from_writer(sink);
    for (&t, q) in obs.t.iter().zip(&obs.q) {
        w.serialize(Row {
            t,
            shoulder: q[0],
            elbow: q[1],
        })
        .map_err(|e| fail(io(e)))?;
    }
    if obs.t.is_empty() {
        w.write_record(COLUMNS).map_err(|e| fail(io(e)))?;
    }
    w.flush().map_err(fail)
}

/// Writes an observation to a CSV file (see [`format_observation`]).
pub fn write_observation(path: &Path, obs: &Observation) -> Result<(), CsvError> {
    let with_path = |e: CsvError| match e {
        CsvError::Write { source, .. } => CsvError::Write {
            path: path.to_path_buf(),
            source,
        },
        other => other,
    };
    let file = std::fs::File::create(path).map_err(|source| CsvError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    write_rows(std::io::BufWriter::new(file), obs).map_err(with_path)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str =
        "t,shoulder,elbow\n0,-1.4,0.2\n0.1,-1.3,0.25\n0.2,-1.2,0.3\n0.3,-1.1,0.35\n0.4,-1.0,0.4\n";

    #[test]
    fn parses_good_file_and_round_trips() {
        let obs = parse_observation(GOOD).expect("good file");
        assert_eq!(obs.t, vec![0.0, 0.1, 0.2, 0.3, 0.4]);
        assert_eq!(obs.q[4], [-1.0, 0.4]);
        let text = format_observation(&obs).expect("format");
        assert_eq!(parse_observation(&text).expect("re-read"), obs);
    }

    #[test]
    fn accepts_reordered_extra_columns_comments_bom_and_crlf() {
        let text = "\u{feff}# recorded by hand\r\nelbow, t ,extra,shoulder\r\n\r\n0.2,0,x,-1.4\r\n0.25,0.1,y,-1.3\r\n0.3,0.2,,-1.2\r\n0.35,0.3,z,-1.1\r\n0.4,0.4,w,-1.0\r\n";
        let obs = parse_observation(text).expect("reordered file");
        assert_eq!(obs.t[1], 0.1);
        assert_eq!(obs.q[1], [-1.3, 0.25]);
    }

    fn err(text: &str) -> String {
        match parse_observation(text) {
            Ok(_) => panic!("expected an error for {text:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn errors_name_the_problem() {
        assert!(err("").contains("empty"));
        assert!(err("0,1,2\n").contains("missing header"));
        let e = err("t,shoulder\n0,1\n");
        assert!(
            e.contains("no column `elbow`") && e.contains("line 1"),
            "{e}"
        );
        assert!(err("t,t,shoulder,elbow\n").contains("twice"));
        let e = err(&GOOD.replace("0.2,-1.2,0.3", "0.2,-1.2"));
        assert!(e.contains("line 4") && e.contains("found 2"), "{e}");
        let e = err(&GOOD.replace("0.2,-1.2,0.3", "0.2,abc,0.3"));
        assert!(
            e.contains("line 4, column `shoulder`") && e.contains("`abc`"),
            "{e}"
        );
        let e = err(&GOOD.replace("0.2,-1.2,0.3", "0.2,-1.2,NaN"));
        assert!(
            e.contains("line 4, column `elbow`") && e.contains("not finite"),
            "{e}"
        );
        let e = err(&GOOD.replace("0.2,-1.2,0.3", "0.2,inf,0.3"));
        assert!(
            e.contains("column `shoulder`") && e.contains("not finite"),
            "{e}"
        );
        let e = err(&GOOD.replace("0.3,-1.1", "0.2,-1.1"));
        assert!(
            e.contains("line 5") && e.contains("does not increase"),
            "{e}"
        );
        assert!(e.contains("line 4"), "{e}");
        let e = err("t,shoulder,elbow\n0,1,2\n1,1,2\n");
        assert!(
            e.contains("only 2 samples") && e.contains("at least 5"),
            "{e}"
        );
    }

    #[test]
    fn file_errors_name_the_file() {
        let missing = Path::new("/nonexistent/dir/obs.csv");
        let e = read_observation(missing)
            .expect_err("missing file")
            .to_string();
        assert!(e.contains("/nonexistent/dir/obs.csv"), "{e}");
    }
}
