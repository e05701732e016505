//! The journal of a part in progress (`journal/part-N.jnl`): finished rows appended as they
//! come, so a SIGKILL loses only the cases in flight. Written only by the lease holder;
//! append-only; each record is `TJR1`, the payload length (u64 LE), the payload's SHA-256, then
//! the payload: the rows as a Parquet file and the retained trajectories of those rows as
//! another (length-prefixed, u64 LE; length 0 for none). Reading stops at the first record that
//! is truncated or fails its checksum and cuts the file there, so a torn append is dropped and
//! its cases simply run again. When the part closes the journal's rows are folded into the part
//! file (the same bytes as if they had never left memory) and the journal is removed.

use super::layout::sha256;
use anyhow::{Context, Result};
use arrow_array::{Array, RecordBatch, UInt64Array};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 4] = b"TJR1";
const HEADER: usize = 4 + 8 + 32;
/// Largest payload accepted when reading (a corrupt length cannot make us allocate more).
const MAX_PAYLOAD: u64 = 1 << 32;

/// Rows (and trajectories) recovered from a journal, one batch per case, keyed by case id.
#[derive(Debug, Default)]
pub struct Recovered {
    /// One-row batches of the cases table.
    pub rows: Vec<(u64, RecordBatch)>,
    /// The trajectory rows of each retained case.
    pub trajs: Vec<(u64, RecordBatch)>,
    /// Records dropped (torn or corrupt tail).
    pub dropped_bytes: u64,
}

/// An open journal, appended to by the lease holder.
pub struct Journal {
    file: std::fs::File,
    path: PathBuf,
}

impl Journal {
    /// Opens (creating) the journal at `path` for appending.
    pub fn open(path: &Path) -> Result<Journal> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("{}: cannot open the journal", path.display()))?;
        Ok(Journal {
            file,
            path: path.to_path_buf(),
        })
    }

    /// Appends one record (one `write` call) and syncs it.
    pub fn append(&mut self, rows: &RecordBatch, traj: Option<&RecordBatch>) -> Result<()> {
        let cases = super::dataset::parquet_bytes(rows, &[])?;
        let traj = match traj {
            Some(t) => super::dataset::parquet_bytes(t, &[])?,
            None => Vec::new(),
        };
        let mut payload = Vec::with_capacity(16 + cases.len() + traj.len());
        payload.extend_from_slice(&(cases.len() as u64).to_le_bytes());
        payload.extend_from_slice(&cases);
        payload.extend_from_slice(&(traj.len() as u64).to_le_bytes());
        payload.extend_from_slice(&traj);
        let mut rec = Vec::with_capacity(HEADER + payload.len());
        rec.extend_from_slice(MAGIC);
        rec.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        rec.extend_from_slice(&hex_to_bytes(&sha256(&payload)));
        rec.extend_from_slice(&payload);
        self.file
            .write_all(&rec)
            .and_then(|()| self.file.sync_data())
            .with_context(|| format!("{}: cannot append to the journal", self.path.display()))
    }
}

fn hex_to_bytes(h: &str) -> Vec<u8> {
    (0..h.len() / 2)
        .filter_map(|i| u8::from_str_radix(&h[2 * i..2 * i + 2], 16).ok())
        .collect()
}

/// Reads the valid records of the journal at `path` (none if it does not exist), keeps the rows
/// whose case ids lie in `ids` and whose columns match `schema`, and truncates a torn tail.
pub fn recover(
    path: &Path,
    ids: std::ops::Range<u64>,
    schema: &arrow_schema::Schema,
) -> Result<Recovered> {
    read(path, ids, schema, true)
}

/// [`recover`], optionally leaving the file untouched (`cut = false`: for `status`).
pub fn read(
    path: &Path,
    ids: std::ops::Range<u64>,
    schema: &arrow_schema::Schema,
    cut: bool,
) -> Result<Recovered> {
    let mut bytes = Vec::new();
    match std::fs::File::open(path) {
        Ok(mut f) => {
            f.read_to_end(&mut bytes)
                .with_context(|| format!("{}: cannot read the journal", path.display()))?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Recovered::default()),
        Err(e) => return Err(e).with_context(|| format!("{}: cannot open", path.display())),
    }
    let mut out = Recovered::default();
    let mut at = 0usize;
    while let Some((payload, next)) = record_at(&bytes, at) {
        match decode(payload, &ids, schema) {
            Some((rows, trajs)) => {
                out.rows.extend(rows);
                out.trajs.extend(trajs);
            }
            None => break,
        }
        at = next;
    }
    if at < bytes.len() {
        out.dropped_bytes = (bytes.len() - at) as u64;
    }
    if at < bytes.len() && cut {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .with_context(|| format!("{}: cannot open", path.display()))?;
        f.set_len(at as u64)
            .with_context(|| format!("{}: cannot cut a torn record", path.display()))?;
    }
    Ok(out)
}

/// The payload of the record at `at` and the offset after it, if it is whole and intact.
fn record_at(bytes: &[u8], at: usize) -> Option<(&[u8], usize)> {
    let head = bytes.get(at..at + HEADER)?;
    if &head[..4] != MAGIC {
        return None;
    }
    let len = u64::from_le_bytes(head[4..12].try_into().ok()?);
    if len > MAX_PAYLOAD {
        return None;
    }
    let end = at + HEADER + usize::try_from(len).ok()?;
    let payload = bytes.get(at + HEADER..end)?;
    (hex_to_bytes(&sha256(payload)) == head[12..44]).then_some((payload, end))
}

type Keyed = Vec<(u64, RecordBatch)>;

fn decode(
    payload: &[u8],
    ids: &std::ops::Range<u64>,
    schema: &arrow_schema::Schema,
) -> Option<(Keyed, Keyed)> {
    let (cases, rest) = split_len(payload)?;
    let (traj, _) = split_len(rest)?;
    let rows = read_batches(cases)?;
    if rows.iter().any(|b| b.schema().fields() != schema.fields()) {
        return None;
    }
    let rows = by_case(&rows)?;
    if rows
        .iter()
        .any(|(id, b)| !ids.contains(id) || b.num_rows() != 1)
    {
        return None;
    }
    let trajs = if traj.is_empty() {
        Vec::new()
    } else {
        by_case(&read_batches(traj)?)?
    };
    Some((rows, trajs))
}

fn split_len(b: &[u8]) -> Option<(&[u8], &[u8])> {
    let n = usize::try_from(u64::from_le_bytes(b.get(..8)?.try_into().ok()?)).ok()?;
    Some((b.get(8..8 + n)?, b.get(8 + n..)?))
}

fn read_batches(bytes: &[u8]) -> Option<Vec<RecordBatch>> {
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(
        bytes::Bytes::copy_from_slice(bytes),
    )
    .ok()?
    .build()
    .ok()?;
    reader.collect::<Result<Vec<_>, _>>().ok()
}

/// Splits batches (first column `case_id`, rows grouped by case) into one batch per case.
pub fn by_case(batches: &[RecordBatch]) -> Option<Keyed> {
    let mut out = Vec::new();
    for b in batches {
        let ids = b.column(0).as_any().downcast_ref::<UInt64Array>()?;
        let mut start = 0;
        for i in 1..=ids.len() {
            if i == ids.len() || ids.value(i) != ids.value(start) {
                out.push((ids.value(start), b.slice(start, i - start)));
                start = i;
            }
        }
    }
    Some(out)
}
