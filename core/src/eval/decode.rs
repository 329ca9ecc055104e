//! Reading a trace element's JSON straight into a reused [`Env`]: what a
//! walk over a whole trace (the impact count) does instead of building a
//! [`crate::trace::TraceElement`] it throws away.
//!
//! A small scanner of its own rather than serde: the element's shape is
//! fixed, and a general deserializer spent most of a walk validating keys
//! as UTF-8 and matching them through visitors. It takes only elements that
//! bind cleanly and whose every part it reads as `serde_json` would:
//! anything else (a missing or ill-typed value, an unknown state, a key
//! given twice, an escape in a string, a number out of range, nesting
//! deeper than [`MAX_DEPTH`]) makes it answer `None`, and the caller reads
//! the element the ordinary way, which gives the same result or the error
//! to show. So the two never disagree on what an element means
//! (`core/tests/decoder_agrees.rs`).
//!
//! Numbers go through `str::parse::<f64>`, which rounds correctly, as
//! `serde_json` does with `float_roundtrip`: the same bits, `-0` included.

use nalgebra::Vector2;

use super::{Env, Value};
use crate::machine::{Machine, Slot};
use crate::types::Type;

/// How deep an ignored value may nest before the decoder leaves the
/// element to the ordinary reader (whose own limit is 128).
const MAX_DEPTH: usize = 32;

/// 10^0 to 10^22: every one exact in an f64.
const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Reads trace elements' JSON straight into an [`Env`] for one machine.
#[derive(Debug)]
pub struct Decoder<'m> {
    machine: &'m Machine,
    /// Which inputs, then which vars, the element being read has given.
    given: Vec<bool>,
}

impl<'m> Decoder<'m> {
    pub fn new(machine: &'m Machine) -> Decoder<'m> {
        Decoder {
            machine,
            given: vec![false; machine.inputs.len() + machine.vars.len()],
        }
    }

    /// An environment of the right shape for [`Decoder::decode`] to fill.
    pub fn env(&self) -> Env {
        Env {
            state: self.machine.start,
            inputs: vec![Value::Num(0.0); self.machine.inputs.len()],
            vars: vec![Value::Num(0.0); self.machine.vars.len()],
        }
    }

    /// Reads the element `json` (SPEC §5) into `env` (from
    /// [`Decoder::env`]) and gives its `t`, when the element binds cleanly;
    /// `None` when it does not, and [`super::bind`] on the parsed element
    /// says why.
    pub fn decode(&mut self, json: &[u8], env: &mut Env) -> Option<u64> {
        self.given.fill(false);
        // Valid UTF-8 as a whole (outside strings JSON is ASCII), so that
        // each piece is a `&str` without a check of its own.
        let text = std::str::from_utf8(json).ok()?;
        let mut scan = Scan {
            text,
            bytes: json,
            at: 0,
        };
        let t = self.element(&mut scan, env)?;
        scan.space();
        (scan.at == json.len() && self.given.iter().all(|&given| given)).then_some(t)
    }

    fn element(&mut self, scan: &mut Scan<'_>, env: &mut Env) -> Option<u64> {
        let (input_given, var_given) = self.given.split_at_mut(self.machine.inputs.len());
        let mut t = None;
        let mut state = None;
        let (mut inputs, mut vars, mut stamp) = (false, false, false);
        scan.object(|scan, key| {
            match key {
                "t" if t.is_none() => t = Some(scan.index()?),
                "state" if state.is_none() => {
                    state = Some(self.machine.state_named(scan.string()?)?);
                }
                "inputs" if !inputs => {
                    inputs = true;
                    slots(scan, &self.machine.inputs, input_given, &mut env.inputs)?;
                }
                "vars" if !vars => {
                    vars = true;
                    slots(scan, &self.machine.vars, var_given, &mut env.vars)?;
                }
                "stamp" if !stamp => {
                    stamp = true;
                    if scan.peek()? == b'n' {
                        scan.word(b"null")?;
                    } else {
                        scan.number()?;
                    }
                }
                // A key given twice: the ordinary reader refuses it.
                "t" | "state" | "inputs" | "vars" | "stamp" => return None,
                _ => scan.skip(0)?,
            }
            Some(())
        })?;
        env.state = state?;
        t
    }
}

/// `inputs` or `vars`: each declared slot's value by its type, the other
/// keys skipped. As in a parsed element, a key given twice keeps its last
/// value.
fn slots(
    scan: &mut Scan<'_>,
    slots: &[Slot],
    given: &mut [bool],
    values: &mut [Value],
) -> Option<()> {
    scan.object(|scan, key| {
        let Some(i) = slots.iter().position(|slot| slot.name == key) else {
            return scan.skip(0);
        };
        values[i] = match slots[i].ty {
            Type::Num => Value::Num(scan.number()?),
            Type::Bool => Value::Bool(scan.boolean()?),
            Type::Vec2 => {
                scan.expect(b'[')?;
                let x = scan.number()?;
                scan.expect(b',')?;
                let y = scan.number()?;
                scan.expect(b']')?;
                Value::Vec2(Vector2::new(x, y))
            }
            Type::State | Type::Error => return None,
        };
        given[i] = true;
        Some(())
    })
}

/// A cursor over JSON text. Every reader answers `None` for text it does
/// not take, valid JSON or not.
struct Scan<'a> {
    text: &'a str,
    /// `text`'s bytes.
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Scan<'a> {
    fn space(&mut self) {
        while let Some(b' ' | b'\t' | b'\n' | b'\r') = self.bytes.get(self.at) {
            self.at += 1;
        }
    }

    /// The next byte after white space, not taken.
    fn peek(&mut self) -> Option<u8> {
        self.space();
        self.bytes.get(self.at).copied()
    }

    fn expect(&mut self, byte: u8) -> Option<()> {
        (self.peek()? == byte).then(|| self.at += 1)
    }

    fn word(&mut self, word: &[u8]) -> Option<()> {
        self.space();
        let end = self.at + word.len();
        (self.bytes.get(self.at..end)? == word).then(|| self.at = end)
    }

    fn boolean(&mut self) -> Option<bool> {
        match self.peek()? {
            b't' => self.word(b"true").map(|()| true),
            b'f' => self.word(b"false").map(|()| false),
            _ => None,
        }
    }

    /// A string with no escape.
    fn string(&mut self) -> Option<&'a str> {
        self.expect(b'"')?;
        let start = self.at;
        let len = self.bytes[start..]
            .iter()
            .position(|&b| b == b'"' || b == b'\\' || b < 0x20)?;
        if self.bytes[start + len] != b'"' {
            return None;
        }
        self.at += len + 1;
        self.text.get(start..start + len)
    }

    /// An object: `entry` reads each value after its key.
    fn object(&mut self, mut entry: impl FnMut(&mut Self, &'a str) -> Option<()>) -> Option<()> {
        self.expect(b'{')?;
        self.items(b'}', |scan| {
            let key = scan.string()?;
            scan.expect(b':')?;
            entry(scan, key)
        })
    }

    /// The items of an object or array up to `close`, once its opening
    /// bracket is read: none, or `item` each time, with commas between.
    fn items(&mut self, close: u8, mut item: impl FnMut(&mut Self) -> Option<()>) -> Option<()> {
        if self.peek()? == close {
            self.at += 1;
            return Some(());
        }
        loop {
            item(self)?;
            match self.peek()? {
                b',' => self.at += 1,
                byte if byte == close => {
                    self.at += 1;
                    return Some(());
                }
                _ => return None,
            }
        }
    }

    /// A JSON number (RFC 8259 §6) as the nearest f64; `None` when out of
    /// range, as `serde_json` refuses it.
    fn number(&mut self) -> Option<f64> {
        self.space();
        let bytes = self.bytes;
        let start = self.at;
        let mut i = start;
        // The digits as an integer and a power of ten, while they fit
        // Clinger's fast path: a mantissa of at most 2^53 times an exact
        // power of ten (10^0 to 10^22) is one correctly rounded operation
        // from the nearest f64, which is what the full parse gives.
        let mut mantissa: u64 = 0;
        let mut exact = true;
        let mut power: i32 = 0;
        let mut digits = |i: &mut usize, fraction: bool| {
            let from = *i;
            while let Some(&b) = bytes.get(*i).filter(|b| b.is_ascii_digit()) {
                *i += 1;
                if mantissa < 1 << 49 {
                    mantissa = mantissa * 10 + u64::from(b - b'0');
                    power -= i32::from(fraction);
                } else {
                    exact = false;
                }
            }
            *i > from
        };
        let negative = bytes.get(i) == Some(&b'-');
        if negative {
            i += 1;
        }
        match bytes.get(i)? {
            b'0' => i += 1,
            b'1'..=b'9' => {
                digits(&mut i, false);
            }
            _ => return None,
        }
        if bytes.get(i) == Some(&b'.') {
            i += 1;
            if !digits(&mut i, true) {
                return None;
            }
        }
        if let Some(b'e' | b'E') = bytes.get(i) {
            i += 1;
            let sign = match bytes.get(i) {
                Some(b'-') => {
                    i += 1;
                    -1
                }
                Some(b'+') => {
                    i += 1;
                    1
                }
                _ => 1,
            };
            let from = i;
            let mut exponent: i32 = 0;
            while let Some(&b) = bytes.get(i).filter(|b| b.is_ascii_digit()) {
                exponent = (exponent * 10 + i32::from(b - b'0')).min(10_000);
                i += 1;
            }
            if i == from {
                return None;
            }
            power += sign * exponent;
        }
        self.at = i;
        let x = match usize::try_from(power.unsigned_abs()) {
            Ok(k) if exact && k < POWERS_OF_TEN.len() => {
                let magnitude = if power < 0 {
                    mantissa as f64 / POWERS_OF_TEN[k]
                } else {
                    mantissa as f64 * POWERS_OF_TEN[k]
                };
                if negative { -magnitude } else { magnitude }
            }
            _ => self.text.get(start..i)?.parse().ok()?,
        };
        x.is_finite().then_some(x)
    }

    /// A `t`: a non-negative integer that fits in u64.
    fn index(&mut self) -> Option<u64> {
        self.space();
        let bytes = self.bytes;
        let start = self.at;
        let mut value: u64 = 0;
        let mut i = start;
        while let Some(&b) = bytes.get(i).filter(|b| b.is_ascii_digit()) {
            value = value.checked_mul(10)?.checked_add(u64::from(b - b'0'))?;
            i += 1;
        }
        // No leading zero (JSON), and no fraction or exponent (not a u64).
        let len = i - start;
        if len == 0 || (len > 1 && bytes[start] == b'0') {
            return None;
        }
        if let Some(b'.' | b'e' | b'E') = bytes.get(i) {
            return None;
        }
        self.at = i;
        Some(value)
    }

    /// Any JSON value, read and dropped, with the limits of the readers.
    fn skip(&mut self, depth: usize) -> Option<()> {
        if depth > MAX_DEPTH {
            return None;
        }
        match self.peek()? {
            b'"' => self.string().map(drop),
            b'{' => self.object(|scan, _| scan.skip(depth + 1)),
            b'[' => {
                self.at += 1;
                self.items(b']', |scan| scan.skip(depth + 1))
            }
            b't' => self.word(b"true"),
            b'f' => self.word(b"false"),
            b'n' => self.word(b"null"),
            _ => self.number().map(drop),
        }
    }
}
