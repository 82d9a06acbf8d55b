//! A streaming MCAP writer for many small messages: records are laid out straight into the
//! chunk buffer and each chunk is compressed with zstd in one call.
//!
//! Why not the `mcap` crate's writer: it streams every record through a zstd encoder and
//! binrw, about 0.4 us per message here, and a recording has one message per sample and signal
//! group (several million a second). Laying records out by hand costs a few ns each; the
//! crate still reads every file we write (tests, `--recover`) as an independent check.
//!
//! Layout (MCAP v0 specification): magic, Header, then per checkpoint or full chunk the
//! Schema/Channel records first seen since the last chunk, one zstd Chunk, and its Message
//! Index records; Metadata records as they come; at finish Data End (with the data section
//! CRC), the summary (schemas, channels, statistics, chunk and metadata indexes), Summary
//! Offsets and the Footer (with the summary CRC), magic. Every CRC is computed. A crash
//! keeps every chunk already written; `ipm record --recover` rebuilds the summary.

use std::collections::BTreeMap;
use std::io::{self, Write};

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Bytes of a Message record before its data: opcode, length, channel, sequence, two times.
const MESSAGE_OVERHEAD: usize = 1 + 8 + 2 + 4 + 8 + 8;

/// Little-endian record content builder.
#[derive(Default)]
struct Rec(Vec<u8>);

impl Rec {
    fn u8(&mut self, v: u8) -> &mut Self {
        self.0.push(v);
        self
    }
    fn u16(&mut self, v: u16) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u32(&mut self, v: u32) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u64(&mut self, v: u64) -> &mut Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn str(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32);
        self.0.extend_from_slice(s.as_bytes());
        self
    }
    fn bytes32(&mut self, b: &[u8]) -> &mut Self {
        self.u32(b.len() as u32);
        self.0.extend_from_slice(b);
        self
    }
    fn str_map(&mut self, m: &BTreeMap<String, String>) -> &mut Self {
        let mut inner = Rec::default();
        for (k, v) in m {
            inner.str(k).str(v);
        }
        self.bytes32(&inner.0)
    }
    /// The record with its opcode and length prefix.
    fn framed(&self, opcode: u8) -> Vec<u8> {
        let mut out = Vec::with_capacity(9 + self.0.len());
        out.push(opcode);
        out.extend_from_slice(&(self.0.len() as u64).to_le_bytes());
        out.extend_from_slice(&self.0);
        out
    }
}

struct Schema {
    id: u16,
    name: String,
    encoding: String,
    data: Vec<u8>,
}

struct Channel {
    id: u16,
    schema_id: u16,
    topic: String,
    encoding: String,
    metadata: BTreeMap<String, String>,
}

impl Schema {
    fn record(&self) -> Vec<u8> {
        let mut r = Rec::default();
        r.u16(self.id)
            .str(&self.name)
            .str(&self.encoding)
            .bytes32(&self.data);
        r.framed(op::SCHEMA)
    }
}

impl Channel {
    fn record(&self) -> Vec<u8> {
        let mut r = Rec::default();
        r.u16(self.id)
            .u16(self.schema_id)
            .str(&self.topic)
            .str(&self.encoding)
            .str_map(&self.metadata);
        r.framed(op::CHANNEL)
    }
}

struct ChunkIndex {
    start_time: u64,
    end_time: u64,
    offset: u64,
    length: u64,
    message_index_offsets: BTreeMap<u16, u64>,
    message_index_length: u64,
    compressed_size: u64,
    uncompressed_size: u64,
}

/// An MCAP file being written to `W` (any `Write`; no seeking needed).
pub struct McapWriter<W: Write> {
    out: W,
    /// Bytes written so far (the next record's offset).
    position: u64,
    data_crc: crc32fast::Hasher,
    compressor: zstd::bulk::Compressor<'static>,
    chunk_size: usize,
    /// Uncompressed records of the open chunk.
    chunk: Vec<u8>,
    chunk_times: Option<(u64, u64)>,
    /// Per channel id: (log_time, offset in the chunk) of the open chunk's messages.
    chunk_index: Vec<Vec<(u64, u64)>>,
    compressed: Vec<u8>,
    schemas: Vec<Schema>,
    channels: Vec<Channel>,
    /// Schema and channel records not yet written (written before the next chunk).
    pending_defs: Vec<u8>,
    sequences: Vec<u32>,
    message_counts: Vec<u64>,
    times: Option<(u64, u64)>,
    chunks: Vec<ChunkIndex>,
    metadata_index: Vec<(u64, u64, String)>,
}

impl<W: Write> McapWriter<W> {
    /// Writes the magic and the Header; chunks of about `chunk_size` uncompressed bytes,
    /// compressed at zstd `level` (1: fastest of the normal levels).
    pub fn new(out: W, library: &str, chunk_size: usize, level: i32) -> io::Result<Self> {
        let mut w = Self {
            out,
            position: 0,
            data_crc: crc32fast::Hasher::new(),
            compressor: zstd::bulk::Compressor::new(level)?,
            chunk_size: chunk_size.max(1024),
            chunk: Vec::with_capacity(chunk_size + 4096),
            chunk_times: None,
            chunk_index: Vec::new(),
            compressed: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            pending_defs: Vec::new(),
            sequences: Vec::new(),
            message_counts: Vec::new(),
            times: None,
            chunks: Vec::new(),
            metadata_index: Vec::new(),
        };
        w.emit(MAGIC)?;
        let mut h = Rec::default();
        h.str("").str(library);
        w.emit(&h.framed(op::HEADER))?;
        Ok(w)
    }

    fn emit(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.out.write_all(bytes)?;
        self.data_crc.update(bytes);
        self.position += bytes.len() as u64;
        Ok(())
    }

    /// Adds a schema (ids from 1); an identical one is reused.
    pub fn add_schema(&mut self, name: &str, encoding: &str, data: &[u8]) -> u16 {
        if let Some(s) = self
            .schemas
            .iter()
            .find(|s| s.name == name && s.encoding == encoding && s.data == data)
        {
            return s.id;
        }
        let s = Schema {
            id: self.schemas.len() as u16 + 1,
            name: name.into(),
            encoding: encoding.into(),
            data: data.into(),
        };
        self.pending_defs.extend_from_slice(&s.record());
        self.schemas.push(s);
        self.schemas.len() as u16
    }

    /// How many more channels fit (ids are `u16`).
    pub fn channels_left(&self) -> usize {
        (usize::from(u16::MAX) + 1).saturating_sub(self.channels.len())
    }

    /// Adds a channel; its id. Fails beyond the 65536 ids MCAP's `u16` allows.
    pub fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        encoding: &str,
        metadata: BTreeMap<String, String>,
    ) -> io::Result<u16> {
        let id = u16::try_from(self.channels.len())
            .map_err(|_| io::Error::other("more than 65535 MCAP channels"))?;
        let c = Channel {
            id,
            schema_id,
            topic: topic.into(),
            encoding: encoding.into(),
            metadata,
        };
        self.pending_defs.extend_from_slice(&c.record());
        self.channels.push(c);
        self.chunk_index.push(Vec::new());
        self.sequences.push(0);
        self.message_counts.push(0);
        Ok(id)
    }

    /// Appends one message of `channel` (an id from [`Self::add_channel`]).
    pub fn message(
        &mut self,
        channel: u16,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> io::Result<()> {
        let c = usize::from(channel);
        if c >= self.channels.len() {
            return Err(io::Error::other(format!("unknown MCAP channel {channel}")));
        }
        if self.chunk.len() >= self.chunk_size {
            self.close_chunk()?;
        }
        let offset = self.chunk.len() as u64;
        let seq = self.sequences[c];
        self.sequences[c] = seq.wrapping_add(1);
        self.message_counts[c] += 1;
        let len = (MESSAGE_OVERHEAD - 9 + data.len()) as u64;
        self.chunk.push(op::MESSAGE);
        self.chunk.extend_from_slice(&len.to_le_bytes());
        self.chunk.extend_from_slice(&channel.to_le_bytes());
        self.chunk.extend_from_slice(&seq.to_le_bytes());
        self.chunk.extend_from_slice(&log_time.to_le_bytes());
        self.chunk.extend_from_slice(&publish_time.to_le_bytes());
        self.chunk.extend_from_slice(data);
        self.chunk_index[c].push((log_time, offset));
        let widen = |b: Option<(u64, u64)>| {
            Some(b.map_or((log_time, log_time), |(s, e)| {
                (s.min(log_time), e.max(log_time))
            }))
        };
        self.chunk_times = widen(self.chunk_times);
        self.times = widen(self.times);
        Ok(())
    }

    /// Writes a Metadata record (outside chunks, indexed in the summary).
    pub fn metadata(&mut self, name: &str, metadata: &BTreeMap<String, String>) -> io::Result<()> {
        let mut r = Rec::default();
        r.str(name).str_map(metadata);
        let rec = r.framed(op::METADATA);
        self.metadata_index
            .push((self.position, rec.len() as u64, name.to_string()));
        self.emit(&rec)
    }

    fn flush_defs(&mut self) -> io::Result<()> {
        if !self.pending_defs.is_empty() {
            let defs = std::mem::take(&mut self.pending_defs);
            self.emit(&defs)?;
        }
        Ok(())
    }

    /// Compresses and writes the open chunk and its message indexes (nothing if empty).
    pub fn close_chunk(&mut self) -> io::Result<()> {
        // Channels first: a reader of a cut-short file knows every channel of the chunk.
        self.flush_defs()?;
        let Some((start_time, end_time)) = self.chunk_times.take() else {
            return Ok(());
        };
        let uncompressed_crc = crc32fast::hash(&self.chunk);
        self.compressed = self.compressor.compress(&self.chunk)?;
        let mut r = Rec::default();
        r.u64(start_time)
            .u64(end_time)
            .u64(self.chunk.len() as u64)
            .u32(uncompressed_crc)
            .str("zstd")
            .u64(self.compressed.len() as u64);
        let content_len = r.0.len() + self.compressed.len();
        let offset = self.position;
        let mut head = Vec::with_capacity(9 + r.0.len());
        head.push(op::CHUNK);
        head.extend_from_slice(&(content_len as u64).to_le_bytes());
        head.extend_from_slice(&r.0);
        self.emit(&head)?;
        let compressed = std::mem::take(&mut self.compressed);
        let written = self.emit(&compressed);
        self.compressed = compressed;
        written?;
        let length = self.position - offset;
        let mut message_index_offsets = BTreeMap::new();
        let index_start = self.position;
        for c in 0..self.chunk_index.len() {
            if self.chunk_index[c].is_empty() {
                continue;
            }
            let entries = std::mem::take(&mut self.chunk_index[c]);
            let mut r = Rec::default();
            r.u16(c as u16).u32((entries.len() * 16) as u32);
            for (t, o) in &entries {
                r.u64(*t).u64(*o);
            }
            message_index_offsets.insert(c as u16, self.position);
            self.emit(&r.framed(op::MESSAGE_INDEX))?;
            // Keep the allocation for the next chunk.
            let mut entries = entries;
            entries.clear();
            self.chunk_index[c] = entries;
        }
        self.chunks.push(ChunkIndex {
            start_time,
            end_time,
            offset,
            length,
            message_index_offsets,
            message_index_length: self.position - index_start,
            compressed_size: self.compressed.len() as u64,
            uncompressed_size: self.chunk.len() as u64,
        });
        self.chunk.clear();
        Ok(())
    }

    /// Closes the open chunk and flushes the output: everything so far survives a crash.
    pub fn checkpoint(&mut self) -> io::Result<()>
    where
        W: Write,
    {
        self.close_chunk()?;
        self.out.flush()
    }

    /// Writes Data End, the summary and the Footer; returns the output.
    pub fn finish(mut self) -> io::Result<W> {
        self.close_chunk()?;
        let mut de = Rec::default();
        de.u32(self.data_crc.clone().finalize());
        let rec = de.framed(op::DATA_END);
        self.out.write_all(&rec)?;
        self.position += rec.len() as u64;

        let summary_start = self.position;
        let mut summary = Vec::new();
        let mut offsets: Vec<(u8, u64, u64)> = Vec::new();
        let mut group = |summary: &mut Vec<u8>, opcode: u8, records: Vec<Vec<u8>>| {
            if records.is_empty() {
                return;
            }
            let start = summary_start + summary.len() as u64;
            for r in records {
                summary.extend_from_slice(&r);
            }
            offsets.push((opcode, start, summary_start + summary.len() as u64 - start));
        };
        group(
            &mut summary,
            op::SCHEMA,
            self.schemas.iter().map(Schema::record).collect(),
        );
        group(
            &mut summary,
            op::CHANNEL,
            self.channels.iter().map(Channel::record).collect(),
        );
        let (start, end) = self.times.unwrap_or((0, 0));
        let mut st = Rec::default();
        st.u64(self.message_counts.iter().sum())
            .u16(self.schemas.len() as u16)
            .u32(self.channels.len() as u32)
            .u32(0)
            .u32(self.metadata_index.len() as u32)
            .u32(self.chunks.len() as u32)
            .u64(start)
            .u64(end);
        let mut counts = Rec::default();
        for (c, n) in self.message_counts.iter().enumerate() {
            counts.u16(c as u16).u64(*n);
        }
        st.bytes32(&counts.0);
        group(
            &mut summary,
            op::STATISTICS,
            vec![st.framed(op::STATISTICS)],
        );
        let chunk_records = self
            .chunks
            .iter()
            .map(|c| {
                let mut r = Rec::default();
                r.u64(c.start_time)
                    .u64(c.end_time)
                    .u64(c.offset)
                    .u64(c.length);
                let mut m = Rec::default();
                for (ch, off) in &c.message_index_offsets {
                    m.u16(*ch).u64(*off);
                }
                r.bytes32(&m.0)
                    .u64(c.message_index_length)
                    .str("zstd")
                    .u64(c.compressed_size)
                    .u64(c.uncompressed_size);
                r.framed(op::CHUNK_INDEX)
            })
            .collect();
        group(&mut summary, op::CHUNK_INDEX, chunk_records);
        let meta_records = self
            .metadata_index
            .iter()
            .map(|(offset, length, name)| {
                let mut r = Rec::default();
                r.u64(*offset).u64(*length).str(name);
                r.framed(op::METADATA_INDEX)
            })
            .collect();
        group(&mut summary, op::METADATA_INDEX, meta_records);
        let summary_offset_start = summary_start + summary.len() as u64;
        for (opcode, start, length) in &offsets {
            let mut r = Rec::default();
            r.u8(*opcode).u64(*start).u64(*length);
            summary.extend_from_slice(&r.framed(op::SUMMARY_OFFSET));
        }
        // The footer's CRC covers the summary and the footer up to the CRC field.
        let mut footer = vec![op::FOOTER];
        footer.extend_from_slice(&20u64.to_le_bytes());
        footer.extend_from_slice(&summary_start.to_le_bytes());
        footer.extend_from_slice(&summary_offset_start.to_le_bytes());
        let mut crc = crc32fast::Hasher::new();
        crc.update(&summary);
        crc.update(&footer);
        footer.extend_from_slice(&crc.finalize().to_le_bytes());
        self.out.write_all(&summary)?;
        self.out.write_all(&footer)?;
        self.out.write_all(MAGIC)?;
        self.out.flush()?;
        Ok(self.out)
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.message_counts.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mcap_crate_reads_what_we_write() {
        let mut w = McapWriter::new(Vec::new(), "test", 1024, 1).unwrap();
        let s = w.add_schema("ipm.T", "jsonschema", b"{}");
        assert_eq!(w.add_schema("ipm.T", "jsonschema", b"{}"), s);
        let a = w.add_channel(s, "a", "json", BTreeMap::new()).unwrap();
        w.metadata("m", &BTreeMap::from([("k".into(), "v".into())]))
            .unwrap();
        for i in 0..500u64 {
            w.message(a, i * 10, i * 10, format!("{{\"i\":{i}}}").as_bytes())
                .unwrap();
            if i == 250 {
                let b = w
                    .add_channel(s, "b", "json", BTreeMap::from([("x".into(), "y".into())]))
                    .unwrap();
                w.message(b, i * 10, i * 10, b"{}").unwrap();
                w.checkpoint().unwrap();
            }
        }
        let bytes = w.finish().unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.stats.as_ref().unwrap().message_count, 501);
        assert!(summary.chunk_indexes.len() > 2);
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(msgs.len(), 501);
        assert_eq!(msgs[0].data.as_ref(), b"{\"i\":0}");
        assert_eq!(msgs[251].channel.topic, "b");
        assert_eq!(msgs[251].channel.metadata["x"], "y");
        // The indexed path (summary, chunk and message indexes) finds every message too.
        let mut n = 0;
        for ci in &summary.chunk_indexes {
            for (_, entries) in summary.read_message_indexes(&bytes, ci).unwrap() {
                n += entries.len();
            }
        }
        assert_eq!(n, 501);
    }
}
