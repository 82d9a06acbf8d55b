//! The one byte codec of saved states (FMU states, engine snapshots): a value's fixed binary form
//! is its [`Wire`] impl, written with a [`Writer`] and read back with a [`Reader`].
//!
//! The form: little-endian; every `f64` as its IEEE-754 bits (a round trip is bit-exact, NaN
//! payloads and signed zeros included); `bool` and `Option`'s presence as one byte, 0 or 1;
//! lengths as `u64`; enums as explicit one-byte codes declared once with `stable_codes!`, so a
//! new variant never shifts an old one. The reader checks every length before using it, and a
//! failure names the field it was reading ([`CodecError`]). Versions and checksums belong to the
//! envelope that holds the bytes (`IPMWALK`, `IPMFMUST`).

use std::fmt;

use crate::model::{Input, State, MAX_STATES};
use crate::params::{Params, PARAMS};

/// Why bytes do not decode, naming the field (a dotted path such as `controller.plan.steps`
/// when the value is nested).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CodecError {
    /// The bytes end inside a value.
    Truncated {
        /// The field being read.
        what: String,
    },
    /// A value that is not allowed (an unknown code, a parameter out of range, NaN where a
    /// finite number is needed).
    Invalid {
        /// The field being read.
        what: String,
        /// What is wrong with it.
        why: String,
    },
    /// Bytes left over after the last value.
    Trailing {
        /// What was read completely.
        what: String,
        /// How many bytes were left.
        count: usize,
    },
}

impl CodecError {
    /// An invalid value of `what`.
    pub fn invalid(what: impl Into<String>, why: impl Into<String>) -> Self {
        CodecError::Invalid {
            what: what.into(),
            why: why.into(),
        }
    }

    /// The same error, seen from the value that holds `field` (the path grows outwards).
    pub fn inside(mut self, field: &str) -> Self {
        let what = match &mut self {
            CodecError::Truncated { what }
            | CodecError::Invalid { what, .. }
            | CodecError::Trailing { what, .. } => what,
        };
        *what = if what.is_empty() {
            field.to_string()
        } else {
            format!("{field}.{what}")
        };
        self
    }
}

impl fmt::Display for CodecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = |what: &str| {
            if what.is_empty() {
                "a value".to_string()
            } else {
                what.to_string()
            }
        };
        match self {
            CodecError::Truncated { what } => write!(f, "the state ends inside {}", name(what)),
            CodecError::Invalid { what, why } => write!(f, "{}: {why}", name(what)),
            CodecError::Trailing { what, count } => {
                write!(f, "{count} unread bytes after {}", name(what))
            }
        }
    }
}

impl std::error::Error for CodecError {}

/// A value with a fixed binary form.
pub trait Wire: Sized {
    /// Appends the value.
    fn put(&self, w: &mut Writer);
    /// Reads a value written by [`Wire::put`], checking it.
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError>;
}

/// Appends values to a byte buffer.
#[derive(Debug, Default)]
pub struct Writer(pub Vec<u8>);

impl Writer {
    /// An empty buffer with room for `n` bytes.
    pub fn with_capacity(n: usize) -> Self {
        Writer(Vec::with_capacity(n))
    }
    /// Any value, in its [`Wire`] form.
    pub fn put<T: Wire>(&mut self, v: &T) {
        v.put(self);
    }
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
    /// Raw bytes, no length (magics, hashes).
    pub fn raw(&mut self, b: &[u8]) {
        self.0.extend_from_slice(b);
    }
    /// Length-prefixed bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.raw(b);
    }
    /// Length-prefixed UTF-8 text.
    pub fn text(&mut self, s: &str) {
        self.bytes(s.as_bytes());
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

    /// Any value in its [`Wire`] form; a failure names `what`.
    pub fn get<T: Wire>(&mut self, what: &str) -> Result<T, CodecError> {
        T::take(self).map_err(|e| e.inside(what))
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.at)
    }

    /// Fails unless everything was read.
    pub fn finish(&self, what: &str) -> Result<(), CodecError> {
        match self.remaining() {
            0 => Ok(()),
            count => Err(CodecError::Trailing {
                what: what.to_string(),
                count,
            }),
        }
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], CodecError> {
        let end = self.at.checked_add(n).filter(|e| *e <= self.bytes.len());
        let end = end.ok_or_else(|| CodecError::Truncated {
            what: what.to_string(),
        })?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }
    /// The next `N` bytes as an array.
    pub fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], CodecError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, what)?);
        Ok(a)
    }
    /// One byte.
    pub fn u8(&mut self, what: &str) -> Result<u8, CodecError> {
        Ok(self.array::<1>(what)?[0])
    }
    /// A boolean (0 or 1, anything else is an error).
    pub fn bool(&mut self, what: &str) -> Result<bool, CodecError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(CodecError::invalid(what, format!("{b} is not a boolean"))),
        }
    }
    /// A `u32`.
    pub fn u32(&mut self, what: &str) -> Result<u32, CodecError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    /// A `u64`.
    pub fn u64(&mut self, what: &str) -> Result<u64, CodecError> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }
    /// An `f64`, any value.
    pub fn f64(&mut self, what: &str) -> Result<f64, CodecError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    /// A finite `f64`.
    pub fn finite(&mut self, what: &str) -> Result<f64, CodecError> {
        let v = self.f64(what)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(CodecError::invalid(what, format!("{v} is not finite")))
        }
    }
    /// A length that must fit in the bytes left (so no length is trusted before it is used).
    pub fn length(&mut self, what: &str) -> Result<usize, CodecError> {
        let n = self.u64(what)?;
        match usize::try_from(n) {
            Ok(n) if n <= self.remaining() => Ok(n),
            _ => Err(CodecError::invalid(
                what,
                format!("length {n}, but only {} bytes are left", self.remaining()),
            )),
        }
    }
    /// Length-prefixed bytes.
    pub fn bytes(&mut self, what: &str) -> Result<&'a [u8], CodecError> {
        let n = self.length(what)?;
        self.take(n, what)
    }
    /// Length-prefixed UTF-8 text.
    pub fn text(&mut self, what: &str) -> Result<String, CodecError> {
        let bytes = self.bytes(what)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| CodecError::invalid(what, "not UTF-8"))
    }
}

impl Wire for f64 {
    fn put(&self, w: &mut Writer) {
        w.f64(*self);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        r.f64("")
    }
}

impl Wire for u64 {
    fn put(&self, w: &mut Writer) {
        w.u64(*self);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        r.u64("")
    }
}

impl Wire for u8 {
    fn put(&self, w: &mut Writer) {
        w.u8(*self);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        r.u8("")
    }
}

impl Wire for bool {
    fn put(&self, w: &mut Writer) {
        w.bool(*self);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        r.bool("")
    }
}

impl Wire for usize {
    fn put(&self, w: &mut Writer) {
        w.u64(*self as u64);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let n = r.u64("")?;
        usize::try_from(n).map_err(|_| CodecError::invalid("", format!("{n} is too large")))
    }
}

impl Wire for String {
    fn put(&self, w: &mut Writer) {
        w.text(self);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        r.text("")
    }
}

impl<T: Wire, const N: usize> Wire for [T; N] {
    fn put(&self, w: &mut Writer) {
        for v in self {
            v.put(w);
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let mut v = Vec::with_capacity(N);
        for i in 0..N {
            v.push(T::take(r).map_err(|e| e.inside(&format!("[{i}]")))?);
        }
        v.try_into()
            .map_err(|_| CodecError::invalid("", "array length"))
    }
}

impl<T: Wire> Wire for Option<T> {
    fn put(&self, w: &mut Writer) {
        w.bool(self.is_some());
        if let Some(v) = self {
            v.put(w);
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        if r.bool("")? {
            Ok(Some(T::take(r)?))
        } else {
            Ok(None)
        }
    }
}

/// A struct's [`Wire`] form: its fields in the order listed; a failure names the field.
macro_rules! wire_struct {
    ($t:ty { $($f:ident),* $(,)? }) => {
        impl $crate::codec::Wire for $t {
            fn put(&self, w: &mut $crate::codec::Writer) {
                $( $crate::codec::Wire::put(&self.$f, w); )*
            }
            fn take(r: &mut $crate::codec::Reader<'_>) -> Result<Self, $crate::codec::CodecError> {
                Ok(Self { $( $f: r.get(stringify!($f))?, )* })
            }
        }
    };
}

/// Declares an enum with stable one-byte codes, each written once beside its variant
/// (`Idle = 0`): the enum (`repr(u8)`), `code()`, `from_code()` and its [`Wire`] form all come
/// from that one list, so variable tables and saved states agree and a new variant never shifts
/// an old one.
macro_rules! stable_codes {
    (
        $(#[$meta:meta])*
        $vis:vis enum $t:ident {
            $( $(#[$vmeta:meta])* $v:ident = $c:literal ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[repr(u8)]
        $vis enum $t {
            $( $(#[$vmeta])* $v = $c, )*
        }
        impl $t {
            #[doc = concat!("The stable code of the variant: ", $(stringify!($v), " ", $c, "; ",)* ".")]
            pub fn code(self) -> u8 {
                self as u8
            }
            #[doc = concat!("The variant of a code from [`", stringify!($t), "::code`].")]
            pub fn from_code(code: u8) -> Option<Self> {
                match code { $( $c => Some($t::$v), )* _ => None }
            }
        }
        impl $crate::codec::Wire for $t {
            fn put(&self, w: &mut $crate::codec::Writer) {
                w.u8(self.code());
            }
            fn take(r: &mut $crate::codec::Reader<'_>) -> Result<Self, $crate::codec::CodecError> {
                let code = r.u8("")?;
                $t::from_code(code).ok_or_else(|| {
                    $crate::codec::CodecError::invalid(
                        "",
                        format!(concat!("unknown ", stringify!($t), " code {}"), code),
                    )
                })
            }
        }
    };
}

pub(crate) use {stable_codes, wire_struct};

wire_struct!(Input {
    cop,
    tau_w,
    zdd,
    push
});

impl Wire for Params {
    fn put(&self, w: &mut Writer) {
        PARAMS.len().put(w);
        for spec in PARAMS {
            w.f64(spec.get(self));
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let n = r.get::<usize>("parameter count")?;
        if n != PARAMS.len() {
            return Err(CodecError::invalid(
                "parameter count",
                format!("{n} parameters, this build has {}", PARAMS.len()),
            ));
        }
        let mut p = Params::default();
        for spec in PARAMS {
            let v = r.f64(spec.name)?;
            p.set(spec.name, v)
                .map_err(|e| CodecError::invalid(spec.name, e.to_string()))?;
        }
        Ok(p)
    }
}

impl Wire for State {
    fn put(&self, w: &mut Writer) {
        for v in self.iter() {
            w.f64(*v);
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let a: [f64; MAX_STATES] = Wire::take(r)?;
        Ok(State::from_column_slice(&a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_bit_exactly() {
        let mut w = Writer::default();
        w.put(&-0.0f64);
        w.put(&f64::from_bits(0x7ff8_0000_dead_beef));
        w.put(&"ankle".to_string());
        w.put(&Some(2.5f64));
        w.put(&None::<f64>);
        w.put(&[1u8, 2, 3]);
        let mut r = Reader::new(&w.0);
        assert_eq!(r.get::<f64>("a").map(f64::to_bits), Ok((-0.0f64).to_bits()));
        assert_eq!(
            r.get::<f64>("b").map(f64::to_bits),
            Ok(0x7ff8_0000_dead_beef)
        );
        assert_eq!(r.get::<String>("c").as_deref(), Ok("ankle"));
        assert_eq!(r.get::<Option<f64>>("d"), Ok(Some(2.5)));
        assert_eq!(r.get::<Option<f64>>("e"), Ok(None));
        assert_eq!(r.get::<[u8; 3]>("f"), Ok([1, 2, 3]));
        assert!(r.finish("it").is_ok());
    }

    #[derive(Debug, PartialEq)]
    struct Inner {
        time: f64,
    }
    wire_struct!(Inner { time });
    #[derive(Debug, PartialEq)]
    struct Outer {
        flag: bool,
        inner: Inner,
    }
    wire_struct!(Outer { flag, inner });

    #[test]
    fn failures_name_the_field_path() {
        let mut w = Writer::default();
        w.put(&Outer {
            flag: true,
            inner: Inner { time: 1.0 },
        });
        let e = Reader::new(&w.0[..3]).get::<Outer>("state").unwrap_err();
        assert_eq!(e.to_string(), "the state ends inside state.inner.time");
        let mut bad = w.0.clone();
        bad[0] = 7;
        let e = Reader::new(&bad).get::<Outer>("state").unwrap_err();
        assert_eq!(e.to_string(), "state.flag: 7 is not a boolean");
        let mut long = w.0.clone();
        long.push(0);
        let mut r = Reader::new(&long);
        assert!(r.get::<Outer>("state").is_ok());
        assert_eq!(
            r.finish("state").unwrap_err().to_string(),
            "1 unread bytes after state"
        );
    }

    #[test]
    fn a_length_beyond_the_bytes_is_refused_before_it_is_used() {
        let mut w = Writer::default();
        w.u64(u64::MAX);
        let e = Reader::new(&w.0).bytes("unit state").unwrap_err();
        assert!(e.to_string().starts_with("unit state: length"), "{e}");
    }

    stable_codes! {
        #[derive(Debug, Clone, Copy, PartialEq)]
        enum Gait {
            Walk = 0,
            Run = 7,
        }
    }

    #[test]
    fn stable_codes_are_the_declared_ones() {
        assert_eq!((Gait::Walk.code(), Gait::Run.code()), (0, 7));
        assert_eq!(Gait::from_code(7), Some(Gait::Run));
        assert_eq!(Gait::from_code(1), None);
        let e = Reader::new(&[1]).get::<Gait>("gait").unwrap_err();
        assert_eq!(e.to_string(), "gait: unknown Gait code 1");
    }
}
