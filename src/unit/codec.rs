//! A small little-endian byte codec for snapshots: every `f64` as its IEEE bits (so a round
//! trip is bit-exact, NaN payloads and signed zeros included), lengths and texts with a `u32`
//! prefix. The [`Reader`] checks every length before using it and names what it was reading
//! when the bytes end or a value is invalid.

use crate::model::Input;
use crate::params::{Params, PARAMS};

/// A failed decode: the message names the field.
pub type Fail = String;

/// Appends values to a byte buffer.
#[derive(Debug, Default)]
pub struct Writer(pub Vec<u8>);

impl Writer {
    /// One byte.
    pub fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    /// A boolean as 0 or 1.
    pub fn bool(&mut self, v: bool) {
        self.u8(u8::from(v));
    }
    /// A `u32`.
    pub fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// A `u64`.
    pub fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// An `f64` as its bits.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// Presence byte plus value (0 when absent).
    pub fn opt_f64(&mut self, v: Option<f64>) {
        self.bool(v.is_some());
        self.f64(v.unwrap_or(0.0));
    }
    /// Length-prefixed bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.0.extend_from_slice(b);
    }
    /// Length-prefixed UTF-8 text.
    pub fn text(&mut self, s: &str) {
        self.bytes(s.as_bytes());
    }
    /// A model input (CoP, torque, vertical acceleration, push).
    pub fn input(&mut self, u: &Input) {
        let Input {
            cop,
            tau_w,
            zdd,
            push,
        } = *u;
        for v in [cop, tau_w, zdd, push] {
            self.f64(v);
        }
    }
    /// The core parameters, count first.
    pub fn params(&mut self, p: &Params) {
        self.u32(PARAMS.len() as u32);
        for spec in PARAMS {
            self.f64(spec.get(p));
        }
    }
}

/// Reads values front to back.
#[derive(Debug)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader over `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }

    /// A reader over `bytes` starting at `at`.
    pub fn at(bytes: &'a [u8], at: usize) -> Self {
        Self { bytes, at }
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.at)
    }

    /// Fails unless everything was read.
    pub fn finish(&self, what: &str) -> Result<(), Fail> {
        match self.remaining() {
            0 => Ok(()),
            n => Err(format!("{n} unread bytes after {what}")),
        }
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], Fail> {
        let end = self.at.checked_add(n).filter(|e| *e <= self.bytes.len());
        let end = end.ok_or_else(|| format!("the state ends inside {what}"))?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }
    /// The next `N` bytes as an array.
    pub fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], Fail> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, what)?);
        Ok(a)
    }
    /// One byte.
    pub fn u8(&mut self, what: &str) -> Result<u8, Fail> {
        Ok(self.array::<1>(what)?[0])
    }
    /// A boolean (0 or 1, anything else is an error).
    pub fn bool(&mut self, what: &str) -> Result<bool, Fail> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(format!("{what}: {b} is not a boolean")),
        }
    }
    /// A `u32`.
    pub fn u32(&mut self, what: &str) -> Result<u32, Fail> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    /// A `u64`.
    pub fn u64(&mut self, what: &str) -> Result<u64, Fail> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }
    /// An `f64`, any value.
    pub fn f64(&mut self, what: &str) -> Result<f64, Fail> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    /// A finite `f64`.
    pub fn finite(&mut self, what: &str) -> Result<f64, Fail> {
        let v = self.f64(what)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{what} = {v} is not finite"))
        }
    }
    /// Presence byte plus finite value.
    pub fn opt_f64(&mut self, what: &str) -> Result<Option<f64>, Fail> {
        let some = self.bool(what)?;
        let v = self.finite(what)?;
        Ok(some.then_some(v))
    }
    /// Length-prefixed bytes.
    pub fn bytes(&mut self, what: &str) -> Result<&'a [u8], Fail> {
        let n = self.u32(what)? as usize;
        self.take(n, what)
    }
    /// Length-prefixed UTF-8 text.
    pub fn text(&mut self, what: &str) -> Result<String, Fail> {
        let bytes = self.bytes(what)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| format!("{what} is not UTF-8"))
    }
    /// A model input; `finite` demands finite values.
    pub fn input(&mut self, what: &str, finite: bool) -> Result<Input, Fail> {
        let mut v = [0.0; 4];
        for x in &mut v {
            *x = if finite {
                self.finite(what)?
            } else {
                self.f64(what)?
            };
        }
        Ok(Input {
            cop: v[0],
            tau_w: v[1],
            zdd: v[2],
            push: v[3],
        })
    }
    /// The core parameters, each checked against its range.
    pub fn params(&mut self, what: &str) -> Result<Params, Fail> {
        let n = self.u32(what)? as usize;
        if n != PARAMS.len() {
            return Err(format!(
                "{what}: {n} parameters, this build has {}",
                PARAMS.len()
            ));
        }
        let mut p = Params::default();
        for spec in PARAMS {
            let v = self.f64(what)?;
            p.set(spec.name, v).map_err(|e| format!("{what}: {e}"))?;
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_and_short_input_names_the_field() {
        let mut w = Writer::default();
        w.f64(-0.0);
        w.text("ankle");
        w.opt_f64(Some(2.5));
        let mut r = Reader::new(&w.0);
        assert_eq!(r.f64("a").map(f64::to_bits), Ok((-0.0f64).to_bits()));
        assert_eq!(r.text("b").as_deref(), Ok("ankle"));
        assert_eq!(r.opt_f64("c"), Ok(Some(2.5)));
        assert!(r.finish("it").is_ok());
        let mut short = Reader::new(&w.0[..3]);
        assert!(short.f64("time").unwrap_err().contains("time"));
    }
}
