//! Time-history output: a [`Trajectory`] as Parquet (zstd, with provenance in the key-value
//! metadata) or CSV, into any writer (a `Vec<u8>` in tests) or atomically into a file
//! (temp file, then rename: a reader never sees half a file).

use anyhow::Result;
use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;
use tether_core::Trajectory;

/// Arrow schema of a trajectory: optional `case_id`, `kind`, then the numeric columns.
pub fn schema(traj: &Trajectory, with_case: bool) -> Arc<Schema> {
    let mut fields = Vec::new();
    if with_case {
        fields.push(Field::new("case_id", DataType::UInt64, false));
    }
    fields.push(Field::new("kind", DataType::Utf8, false));
    for n in &traj.names {
        fields.push(Field::new(n, DataType::Float64, false));
    }
    Arc::new(Schema::new(fields))
}

/// The trajectory as one Arrow record batch.
pub fn to_batch(traj: &Trajectory, case_id: Option<u64>) -> Result<RecordBatch> {
    let mut cols: Vec<ArrayRef> = Vec::new();
    if let Some(id) = case_id {
        cols.push(Arc::new(UInt64Array::from(vec![id; traj.len()])));
    }
    cols.push(Arc::new(StringArray::from_iter_values(
        traj.kind.iter().map(|k| k.as_str()),
    )));
    for c in &traj.columns {
        cols.push(Arc::new(Float64Array::from(c.clone())));
    }
    Ok(RecordBatch::try_new(schema(traj, case_id.is_some()), cols)?)
}

/// Writer properties used for every Parquet file: zstd, provenance metadata.
pub fn writer_properties(metadata: &[(String, String)]) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .set_key_value_metadata(Some(
            metadata
                .iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        ))
        .build()
}

/// Writes the trajectory as Parquet into `w`.
pub fn write_parquet<W: Write + Send>(
    w: W,
    traj: &Trajectory,
    case_id: Option<u64>,
    metadata: &[(String, String)],
) -> Result<()> {
    let batch = to_batch(traj, case_id)?;
    let mut writer = ArrowWriter::try_new(w, batch.schema(), Some(writer_properties(metadata)))?;
    writer.write(&batch)?;
    writer.close()?;
    Ok(())
}

/// Writes the trajectory as CSV (header line, full-precision numbers) into `w`.
pub fn write_csv<W: Write>(mut w: W, traj: &Trajectory) -> Result<()> {
    write!(w, "kind")?;
    for n in &traj.names {
        write!(w, ",{n}")?;
    }
    writeln!(w)?;
    for r in 0..traj.len() {
        write!(w, "{}", traj.kind[r].as_str())?;
        for c in &traj.columns {
            write!(w, ",{:e}", c[r])?;
        }
        writeln!(w)?;
    }
    Ok(())
}

/// Writes a trajectory to a `.parquet` or `.csv` file (by extension), atomically.
pub fn write_file(path: &Path, traj: &Trajectory, metadata: &[(String, String)]) -> Result<()> {
    let mut buf = Vec::new();
    match path.extension().and_then(|e| e.to_str()) {
        Some("parquet") => write_parquet(&mut buf, traj, None, metadata)?,
        Some("csv") => write_csv(&mut buf, traj)?,
        _ => anyhow::bail!(
            "{}: trajectory file must end in .parquet or .csv",
            path.display()
        ),
    }
    crate::atomic::write_atomic(path, &buf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::file::reader::{FileReader, SerializedFileReader};

    #[test]
    fn parquet_round_trip_in_memory() {
        let p = tether_core::Params::paper_tension_only();
        let mut p = p;
        p.events.time_limit_s = 2000.0;
        let (_, traj) = tether_core::simulate(
            &p,
            &tether_core::RunOptions {
                sample_interval_s: Some(100.0),
                wall_limit_s: None,
                cancel: None,
            },
        )
        .unwrap();
        let traj = traj.unwrap();
        let mut buf = Vec::new();
        write_parquet(
            &mut buf,
            &traj,
            Some(7),
            &[("engine".into(), "test".into())],
        )
        .unwrap();
        let reader = SerializedFileReader::new(bytes::Bytes::from(buf)).unwrap();
        let md = reader.metadata().file_metadata();
        assert_eq!(md.num_rows() as usize, traj.len());
        let kv = md.key_value_metadata().unwrap();
        assert!(kv.iter().any(|k| k.key == "engine"));
        let mut csv = Vec::new();
        write_csv(&mut csv, &traj).unwrap();
        let text = String::from_utf8(csv).unwrap();
        assert_eq!(text.lines().count(), traj.len() + 1);
        assert!(text.starts_with("kind,t_s,length_m"));
    }
}
