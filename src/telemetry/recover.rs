//! Salvages an MCAP file cut short (SIGKILL, power loss, full disk): copies every metadata
//! record and every message of the complete chunks into a new, finished file.
//!
//! A killed writer leaves no summary, no footer and usually a half-written chunk; readers that
//! need the summary (PlotJuggler) refuse such a file. The salvage reads records from the start
//! without the end magic and stops at the first damaged record.

use std::collections::{BTreeMap, HashMap};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::read::{LinearReader, MessageStream};
use mcap::records::{MessageHeader, Record};
use mcap::{Compression, WriteOptions};
use serde::Serialize;

use super::sink::create_new_file;
use super::TelemetryError;

/// What a salvage copied.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Recovered {
    /// The new file.
    pub path: PathBuf,
    /// Messages copied.
    pub messages: u64,
    /// Metadata records copied.
    pub metadata: u64,
    /// Why the copy stopped before the end of the input, if it did.
    pub stopped_at: Option<String>,
}

/// The default output name: `run.mcap` -> `run.recovered.mcap`.
pub fn default_output(input: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".into());
    input.with_file_name(format!("{stem}.recovered.mcap"))
}

/// Copies what is readable of `input` into `output` (a free numbered name if it exists).
pub fn recover_mcap(input: &Path, output: &Path) -> Result<Recovered, TelemetryError> {
    let bytes = std::fs::read(input).map_err(|source| TelemetryError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    // Refused before an output exists: a file that does not start like an MCAP has nothing
    // to salvage (a crash cuts files at the end, never at the start).
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(TelemetryError::Mcap {
            path: input.to_path_buf(),
            message: "not an MCAP file (it does not start with the MCAP magic)".into(),
        });
    }
    let (file, path) = create_new_file(output)?;
    let mcap_err = |e: mcap::McapError| TelemetryError::Mcap {
        path: path.clone(),
        message: e.to_string(),
    };
    let mut w = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .library(format!("ipm {} (recovered)", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .map_err(mcap_err)?;
    // One flag converts into the option set the readers take.
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let mut stopped_at = None;

    // Pass 1: metadata records (they sit between chunks).
    let mut metadata = 0;
    match LinearReader::new_with_options(&bytes, options) {
        Ok(reader) => {
            for rec in reader {
                match rec {
                    Ok(Record::Metadata(m)) => {
                        w.write_metadata(&m).map_err(mcap_err)?;
                        metadata += 1;
                    }
                    Ok(_) => {}
                    Err(e) => {
                        stopped_at = Some(e.to_string());
                        break;
                    }
                }
            }
        }
        Err(e) => {
            return Err(TelemetryError::Mcap {
                path: input.to_path_buf(),
                message: format!("not an MCAP file: {e}"),
            })
        }
    }

    // Pass 2: messages of every complete chunk, channels and schemas as met.
    let mut channels: HashMap<u16, u16> = HashMap::new();
    let mut messages = 0;
    let stream =
        MessageStream::new_with_options(&bytes, options).map_err(|e| TelemetryError::Mcap {
            path: input.to_path_buf(),
            message: e.to_string(),
        })?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                stopped_at = Some(e.to_string());
                break;
            }
        };
        let id = match channels.get(&m.channel.id) {
            Some(id) => *id,
            None => {
                let schema_id = match &m.channel.schema {
                    Some(s) => w
                        .add_schema(&s.name, &s.encoding, &s.data)
                        .map_err(mcap_err)?,
                    None => 0,
                };
                let meta: BTreeMap<String, String> = m.channel.metadata.clone();
                let id = w
                    .add_channel(
                        schema_id,
                        &m.channel.topic,
                        &m.channel.message_encoding,
                        &meta,
                    )
                    .map_err(mcap_err)?;
                channels.insert(m.channel.id, id);
                id
            }
        };
        w.write_to_known_channel(
            &MessageHeader {
                channel_id: id,
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
            },
            &m.data,
        )
        .map_err(mcap_err)?;
        messages += 1;
    }
    w.finish().map_err(mcap_err)?;
    drop(w);
    Ok(Recovered {
        path,
        messages,
        metadata,
        stopped_at,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_that_is_not_mcap_is_refused_and_nothing_is_written() {
        let dir = tempfile::tempdir().expect("temp dir");
        let input = dir.path().join("notes.mcap");
        std::fs::write(&input, b"plain text, not a recording\n").expect("write");
        let out = default_output(&input);
        let e = recover_mcap(&input, &out).expect_err("not an MCAP file");
        assert!(e.to_string().contains("not an MCAP file"), "{e}");
        assert!(!out.exists(), "no output for a refused input");
    }
}
