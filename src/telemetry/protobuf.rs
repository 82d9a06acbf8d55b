//! Protobuf encoding of recorded samples, written by hand: every message is a flat list of
//! `double` fields, so both the schema (a `FileDescriptorSet`) and the messages are a few
//! tags and bytes; no code generator or protobuf runtime is needed.
//!
//! One message type per signal group: field 1 is `time` (simulation time, s), fields 2.. the
//! group's signals in order. Names become protobuf identifiers (`[A-Za-z0-9_]`, made unique);
//! the channel metadata keeps the original signal names. Every field is written, zeros too,
//! so a decoder sees the exact value of each sample. A message type many units share ends with
//! a `string` field naming the unit.

/// Protobuf wire type of a 64-bit fixed-size field (`double`).
const WIRE_I64: u64 = 1;
/// Wire type of a length-delimited field.
const WIRE_LEN: u64 = 2;
/// Wire type of a varint field.
const WIRE_VARINT: u64 = 0;

/// `v` as a varint: its bytes and how many there are.
fn varint_bytes(mut v: u64) -> ([u8; 10], usize) {
    let (mut bytes, mut n) = ([0u8; 10], 0);
    while v >= 0x80 {
        bytes[n] = (v as u8) | 0x80;
        v >>= 7;
        n += 1;
    }
    bytes[n] = v as u8;
    (bytes, n + 1)
}

fn varint(out: &mut Vec<u8>, v: u64) {
    let (bytes, n) = varint_bytes(v);
    out.extend_from_slice(&bytes[..n]);
}

fn key(out: &mut Vec<u8>, field: u64, wire: u64) {
    varint(out, (field << 3) | wire);
}

fn len_field(out: &mut Vec<u8>, field: u64, bytes: &[u8]) {
    key(out, field, WIRE_LEN);
    varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

fn varint_field(out: &mut Vec<u8>, field: u64, v: u64) {
    key(out, field, WIRE_VARINT);
    varint(out, v);
}

/// Writes proto3 messages of known types field by field, as prost does: fields in the order
/// they are written (write them in field-number order), scalars equal to their default left
/// out, nested messages length-prefixed after their content is written, so nothing is built
/// or measured twice. Used for Foxglove's messages written at every pose
/// ([`super::foxglove_msgs`]).
pub struct Proto3<'a>(pub &'a mut Vec<u8>);

impl Proto3<'_> {
    /// A `double` field (left out when it is 0; `-0.0` too, as prost does).
    pub fn double(&mut self, field: u64, v: f64) {
        if v != 0.0 {
            key(self.0, field, WIRE_I64);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// A varint field (`uint32`, `bool`, an enum; left out when it is 0).
    pub fn varint(&mut self, field: u64, v: u64) {
        if v != 0 {
            varint_field(self.0, field, v);
        }
    }

    /// A `string` field (left out when empty).
    pub fn string(&mut self, field: u64, s: &str) {
        if !s.is_empty() {
            len_field(self.0, field, s.as_bytes());
        }
    }

    /// A message field (always written, even empty: a set optional field), its content
    /// written by `content`.
    pub fn message(&mut self, field: u64, content: impl FnOnce(&mut Proto3<'_>)) {
        key(self.0, field, WIRE_LEN);
        let at = self.0.len();
        // One byte for the length, the most a message under 128 bytes needs; longer ones
        // move their content up to make room.
        self.0.push(0);
        content(&mut Proto3(self.0));
        let (prefix, n) = varint_bytes((self.0.len() - at - 1) as u64);
        self.0[at] = prefix[0];
        if n > 1 {
            self.0.splice(at + 1..at + 1, prefix[1..n].iter().copied());
        }
    }
}

/// `name` as a protobuf identifier: other characters become `_`, a leading digit gets `_`.
pub fn identifier(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    s
}

/// A flat message type of doubles: `time` then `fields`, with their encoded tags; a shared
/// one ([`FlatMessage::shared`]) ends with the `string` name of the unit each message is of.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatMessage {
    /// Fully qualified name, `ipm.<Name>`.
    pub full_name: String,
    /// Field names (protobuf identifiers, unique, `time` first).
    pub fields: Vec<String>,
    /// A message of zeros with every key in place: a message is this with its doubles
    /// written in (its length never changes, every field is written).
    template: Vec<u8>,
    /// Where each field's double starts in `template`.
    offsets: Vec<usize>,
    /// The name of the trailing `string` field holding the unit (shared messages only).
    pub unit_field: Option<String>,
}

impl FlatMessage {
    /// A message type named `ipm.<name>` with a `time` field and `fields` (sanitised and made
    /// unique).
    pub fn new(name: &str, fields: &[&str]) -> Self {
        let mut names = vec!["time".to_string()];
        for f in fields {
            let base = identifier(f);
            let mut candidate = base.clone();
            let mut n = 2;
            while names.contains(&candidate) {
                candidate = format!("{base}_{n}");
                n += 1;
            }
            names.push(candidate);
        }
        let mut template = Vec::new();
        let mut offsets = Vec::new();
        for field in 1..=names.len() as u64 {
            key(&mut template, field, WIRE_I64);
            offsets.push(template.len());
            template.extend_from_slice(&[0; 8]);
        }
        Self {
            full_name: format!("ipm.{}", identifier(name)),
            fields: names,
            template,
            offsets,
            unit_field: None,
        }
    }

    /// A message type for a channel many units share: [`FlatMessage::new`]'s fields, then the
    /// unit's name as a `string` field (`unit`, made unique), so one channel per signal group
    /// serves a whole study.
    pub fn shared(name: &str, fields: &[&str]) -> Self {
        let mut m = Self::new(&format!("{name}Units"), fields);
        let mut unit = "unit".to_string();
        while m.fields.contains(&unit) {
            unit.insert(0, '_');
        }
        m.unit_field = Some(unit);
        m
    }

    /// The schema: a serialised `google.protobuf.FileDescriptorSet` with one proto3 file
    /// (package `ipm`) holding this message.
    pub fn descriptor_set(&self) -> Vec<u8> {
        let short = self.full_name.trim_start_matches("ipm.");
        let mut message = Vec::new();
        len_field(&mut message, 1, short.as_bytes()); // DescriptorProto.name
        for (i, f) in self.fields.iter().enumerate() {
            let mut field = Vec::new();
            len_field(&mut field, 1, f.as_bytes()); // FieldDescriptorProto.name
            varint_field(&mut field, 3, i as u64 + 1); // number
            varint_field(&mut field, 4, 1); // label: LABEL_OPTIONAL
            varint_field(&mut field, 5, 1); // type: TYPE_DOUBLE
            len_field(&mut message, 2, &field); // DescriptorProto.field
        }
        if let Some(unit) = &self.unit_field {
            let mut field = Vec::new();
            len_field(&mut field, 1, unit.as_bytes());
            varint_field(&mut field, 3, self.fields.len() as u64 + 1);
            varint_field(&mut field, 4, 1);
            varint_field(&mut field, 5, 9); // type: TYPE_STRING
            len_field(&mut message, 2, &field);
        }
        let mut file = Vec::new();
        len_field(&mut file, 1, format!("ipm/{short}.proto").as_bytes()); // name
        len_field(&mut file, 2, b"ipm"); // package
        len_field(&mut file, 4, &message); // message_type
        len_field(&mut file, 12, b"proto3"); // syntax
        let mut set = Vec::new();
        len_field(&mut set, 1, &file); // FileDescriptorSet.file
        set
    }

    /// The `.proto` text of the message (for documentation and for people).
    pub fn proto_text(&self) -> String {
        let short = self.full_name.trim_start_matches("ipm.");
        let mut s = format!("syntax = \"proto3\";\npackage ipm;\nmessage {short} {{\n");
        for (i, f) in self.fields.iter().enumerate() {
            s.push_str(&format!("  double {f} = {};\n", i + 1));
        }
        if let Some(unit) = &self.unit_field {
            s.push_str(&format!("  string {unit} = {};\n", self.fields.len() + 1));
        }
        s.push_str("}\n");
        s
    }

    /// Encodes one message: `values` are the fields in order, `time` first (fields without
    /// a value are 0; values beyond the fields are ignored).
    pub fn encode(&self, out: &mut Vec<u8>, values: impl IntoIterator<Item = f64>) {
        out.clear();
        out.extend_from_slice(&self.template);
        for (&at, v) in self.offsets.iter().zip(values) {
            if let Some(slot) = out.get_mut(at..at + 8) {
                slot.copy_from_slice(&v.to_le_bytes());
            }
        }
    }

    /// Encodes one message of a shared type: the doubles as [`FlatMessage::encode`], then
    /// `unit`.
    pub fn encode_shared(
        &self,
        out: &mut Vec<u8>,
        values: impl IntoIterator<Item = f64>,
        unit: &str,
    ) {
        self.encode(out, values);
        len_field(out, self.fields.len() as u64 + 1, unit.as_bytes());
    }
}

/// Decodes a flat message of doubles (what [`FlatMessage::encode`] writes): the values in
/// field order, `time` first. Other wire types, field numbers out of order or a cut-short
/// message are errors naming the byte offset.
pub fn decode_flat(bytes: &[u8]) -> Result<Vec<f64>, String> {
    match decode_flat_shared(bytes)? {
        (values, None) => Ok(values),
        (_, Some(_)) => {
            Err("a shared message (it names its unit); read it with decode_flat_shared".into())
        }
    }
}

/// Decodes a flat message that may end with its unit's name ([`FlatMessage::encode_shared`]):
/// the doubles, `time` first, and the unit if the message names one.
pub fn decode_flat_shared(bytes: &[u8]) -> Result<(Vec<f64>, Option<String>), String> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let mut k = 0u64;
        let mut shift = 0;
        loop {
            let byte = *bytes
                .get(at)
                .ok_or_else(|| format!("field key cut short at byte {at}"))?;
            at += 1;
            k |= u64::from(byte & 0x7f) << shift;
            shift += 7;
            if byte < 0x80 || shift > 63 {
                break;
            }
        }
        let (field, wire) = (k >> 3, k & 7);
        if wire == WIRE_LEN && field == out.len() as u64 + 1 {
            let (len, used) = read_varint(&bytes[at..])
                .ok_or_else(|| format!("unit length cut short at byte {at}"))?;
            let start = at + used;
            let end = usize::try_from(len)
                .ok()
                .and_then(|n| start.checked_add(n))
                .filter(|&e| e == bytes.len())
                .ok_or_else(|| {
                    format!("byte {at}: the unit name is not the message's last field")
                })?;
            let unit = std::str::from_utf8(&bytes[start..end])
                .map_err(|e| format!("byte {start}: unit name: {e}"))?;
            return Ok((out, Some(unit.to_string())));
        }
        if wire != WIRE_I64 || field != out.len() as u64 + 1 {
            return Err(format!(
                "byte {at}: field {field} of wire type {wire}, expected double field {}",
                out.len() + 1
            ));
        }
        let v = bytes
            .get(at..at + 8)
            .ok_or_else(|| format!("double cut short at byte {at}"))?;
        out.push(f64::from_le_bytes([
            v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7],
        ]));
        at += 8;
    }
    Ok((out, None))
}

/// A varint at the start of `b`: its value and length.
fn read_varint(b: &[u8]) -> Option<(u64, usize)> {
    let mut v = 0u64;
    for (i, byte) in b.iter().enumerate().take(10) {
        v |= u64::from(byte & 0x7f) << (7 * i);
        if *byte < 0x80 {
            return Some((v, i + 1));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads (field number, wire type, payload) triples of a flat message.
    fn fields(mut b: &[u8]) -> Vec<(u64, u64, Vec<u8>)> {
        let mut out = Vec::new();
        while !b.is_empty() {
            let mut k = 0u64;
            let mut shift = 0;
            loop {
                let byte = b[0];
                b = &b[1..];
                k |= u64::from(byte & 0x7f) << shift;
                shift += 7;
                if byte < 0x80 {
                    break;
                }
            }
            let (field, wire) = (k >> 3, k & 7);
            let n = match wire {
                WIRE_I64 => 8,
                WIRE_LEN => {
                    let n = b[0] as usize;
                    b = &b[1..];
                    n
                }
                _ => {
                    let n = b.iter().position(|x| *x < 0x80).unwrap() + 1;
                    n
                }
            };
            out.push((field, wire, b[..n].to_vec()));
            b = &b[n..];
        }
        out
    }

    #[test]
    fn messages_are_tagged_doubles_in_field_order() {
        let m = FlatMessage::new("com", &["x", "x", "1d", "a.b"]);
        assert_eq!(m.fields, ["time", "x", "x_2", "_1d", "a_b"]);
        let mut out = Vec::new();
        m.encode(&mut out, [0.5, -1.0, 0.0, f64::NAN, 2.0]);
        let f = fields(&out);
        assert_eq!(f.len(), 5);
        assert_eq!((f[0].0, f[0].1), (1, WIRE_I64));
        assert_eq!(f[1].2, (-1.0f64).to_le_bytes());
        assert!(f64::from_le_bytes(f[3].2.clone().try_into().unwrap()).is_nan());
        assert_eq!(f[4].0, 5);
        let back = decode_flat(&out).unwrap();
        assert_eq!(back[..3], [0.5, -1.0, 0.0]);
        assert!(back[3].is_nan() && back[4] == 2.0);
        // The buffer is reused: a second message replaces the first.
        m.encode(&mut out, [1.0, 2.0]);
        assert_eq!(decode_flat(&out).unwrap(), [1.0, 2.0, 0.0, 0.0, 0.0]);
        assert!(decode_flat(&out[..out.len() - 1]).is_err());
        assert!(
            decode_flat(&[0x08, 1]).is_err(),
            "a varint field is not ours"
        );
    }

    #[test]
    fn a_shared_message_ends_with_its_unit() {
        let m = FlatMessage::shared("com", &["x", "unit"]);
        assert_eq!(m.full_name, "ipm.comUnits");
        assert_eq!(m.unit_field.as_deref(), Some("_unit"));
        assert!(
            m.proto_text().contains("string _unit = 4;"),
            "{}",
            m.proto_text()
        );
        let mut out = Vec::new();
        m.encode_shared(&mut out, [0.5, 1.0, 2.0], "lipm_ankle_0.1");
        let (values, unit) = decode_flat_shared(&out).unwrap();
        assert_eq!(values, [0.5, 1.0, 2.0]);
        assert_eq!(unit.as_deref(), Some("lipm_ankle_0.1"));
        assert!(decode_flat(&out).is_err(), "not a plain flat message");
        assert!(decode_flat_shared(&out[..out.len() - 1]).is_err());
        let descriptor = fields(&fields(&m.descriptor_set())[0].2)[2].2.clone();
        assert_eq!(
            fields(&descriptor).len(),
            5,
            "name + time + x + unit + _unit"
        );
    }

    #[test]
    fn descriptor_names_the_file_package_message_and_fields() {
        let m = FlatMessage::new("Com", &["x", "xd"]);
        let set = m.descriptor_set();
        let file = &fields(&set)[0];
        assert_eq!(file.0, 1);
        // The file's length fits one byte here, so the payload read above is the whole file.
        let parts = fields(&file.2);
        assert_eq!(parts[0].2, b"ipm/Com.proto");
        assert_eq!(parts[1].2, b"ipm");
        assert_eq!(parts[3].2, b"proto3");
        let msg = fields(&parts[2].2);
        assert_eq!(msg[0].2, b"Com");
        assert_eq!(msg.len(), 4, "name + time + x + xd");
        assert!(m.proto_text().contains("double xd = 3;"));
    }
}
