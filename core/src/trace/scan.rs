//! A scanner of JSON text for the two readers that must be fast on every
//! element of a long trace: [`crate::eval::Decoder`] (an element straight
//! into an `Env`) and the JSON Lines index (each line's `t`, checked).
//!
//! Each reader answers `None` for text it does not take, valid JSON or
//! not: a string with an escape, a number out of range, nesting deeper than
//! [`MAX_DEPTH`]. Its callers then read the text with `serde_json`, which
//! gives the answer or the error to show; so the scanner is only ever
//! stricter than serde, never different. Numbers go through Clinger's fast
//! path or `str::parse::<f64>`, both correctly rounded, as `serde_json`
//! with `float_roundtrip`: the same bits, `-0` included.

/// How deep an ignored value may nest before the scanner leaves the
/// text to serde (whose own limit is 128).
const MAX_DEPTH: usize = 32;

/// 10^0 to 10^22: every one exact in an f64.
const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// A field of a trace element (SPEC §5) that [`element`] leaves to its
/// caller to read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Field {
    State,
    Inputs,
    Vars,
}

/// A whole trace element, `scan` at its start: its `t`, and each of
/// `state`, `inputs` and `vars` read by `field`; `stamp` must be `null` or
/// a number, other keys are skipped (as serde ignores them: any number).
/// `None` when a key is given twice (the ordinary reader refuses it), `t`
/// or `state` is missing, or text follows.
pub(crate) fn element(
    scan: &mut Scan<'_>,
    mut field: impl FnMut(&mut Scan<'_>, Field) -> Option<()>,
) -> Option<u64> {
    let mut t = None;
    let (mut state, mut inputs, mut vars, mut stamp) = (false, false, false, false);
    let once = |seen: &mut bool| (!std::mem::replace(seen, true)).then_some(());
    scan.object(|scan, key| match key {
        "t" if t.is_none() => {
            t = Some(scan.index()?);
            Some(())
        }
        "state" => {
            once(&mut state)?;
            field(scan, Field::State)
        }
        "inputs" => {
            once(&mut inputs)?;
            field(scan, Field::Inputs)
        }
        "vars" => {
            once(&mut vars)?;
            field(scan, Field::Vars)
        }
        "stamp" => {
            once(&mut stamp)?;
            if scan.peek()? == b'n' {
                scan.word(b"null")
            } else {
                scan.number().map(drop)
            }
        }
        "t" => None,
        _ => scan.skip_lexically(0),
    })?;
    (state && scan.at_end()).then_some(t?)
}

/// A cursor over JSON text. Every reader answers `None` for text it does
/// not take, valid JSON or not.
pub(crate) struct Scan<'a> {
    text: &'a str,
    at: usize,
}

impl<'a> Scan<'a> {
    pub(crate) fn new(text: &'a str) -> Scan<'a> {
        Scan { text, at: 0 }
    }

    fn bytes(&self) -> &'a [u8] {
        self.text.as_bytes()
    }

    /// Whether only white space is left.
    #[inline]
    pub(crate) fn at_end(&mut self) -> bool {
        self.space();
        self.at == self.bytes().len()
    }

    #[inline]
    pub(crate) fn space(&mut self) {
        while let Some(b' ' | b'\t' | b'\n' | b'\r') = self.bytes().get(self.at) {
            self.at += 1;
        }
    }

    /// The next byte after white space, not taken.
    #[inline]
    pub(crate) fn peek(&mut self) -> Option<u8> {
        self.space();
        self.bytes().get(self.at).copied()
    }

    #[inline]
    pub(crate) fn expect(&mut self, byte: u8) -> Option<()> {
        (self.peek()? == byte).then(|| self.at += 1)
    }

    pub(crate) fn word(&mut self, word: &[u8]) -> Option<()> {
        self.space();
        let end = self.at + word.len();
        (self.bytes().get(self.at..end)? == word).then(|| self.at = end)
    }

    pub(crate) fn boolean(&mut self) -> Option<bool> {
        match self.peek()? {
            b't' => self.word(b"true").map(|()| true),
            b'f' => self.word(b"false").map(|()| false),
            _ => None,
        }
    }

    /// A string with no escape.
    #[inline]
    pub(crate) fn string(&mut self) -> Option<&'a str> {
        self.expect(b'"')?;
        let start = self.at;
        let len = self.bytes()[start..]
            .iter()
            .position(|&b| b == b'"' || b == b'\\' || b < 0x20)?;
        if self.bytes()[start + len] != b'"' {
            return None;
        }
        self.at += len + 1;
        self.text.get(start..start + len)
    }

    /// An object: `entry` reads each value after its key.
    pub(crate) fn object(
        &mut self,
        mut entry: impl FnMut(&mut Self, &'a str) -> Option<()>,
    ) -> Option<()> {
        self.expect(b'{')?;
        self.items(b'}', |scan| {
            let key = scan.string()?;
            scan.expect(b':')?;
            entry(scan, key)
        })
    }

    /// The items of an object or array up to `close`, once its opening
    /// bracket is read: none, or `item` each time, with commas between.
    pub(crate) fn items(
        &mut self,
        close: u8,
        mut item: impl FnMut(&mut Self) -> Option<()>,
    ) -> Option<()> {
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
    #[inline]
    pub(crate) fn number(&mut self) -> Option<f64> {
        self.scan_number::<true>()
    }

    /// A JSON number: with `VALUE`, [`Scan::number`]; without, only its
    /// text is checked (and `Some(0.0)` given).
    fn scan_number<const VALUE: bool>(&mut self) -> Option<f64> {
        self.space();
        let bytes = self.bytes();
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
                if !VALUE {
                    continue;
                }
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
        if !VALUE {
            return Some(0.0);
        }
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
    #[inline]
    pub(crate) fn index(&mut self) -> Option<u64> {
        self.space();
        let bytes = self.bytes();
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

    /// Any JSON value, read and dropped, with the limits of the readers:
    /// numbers must be in range, as when `serde_json` reads them into a
    /// value (a slot's or another key's in `inputs` or `vars`).
    pub(crate) fn skip(&mut self, depth: usize) -> Option<()> {
        self.skip_value(depth, true)
    }

    /// [`Scan::skip`] with any JSON number, as `serde_json` skips a value
    /// it ignores (`IgnoredAny`: `1e400` too).
    pub(crate) fn skip_lexically(&mut self, depth: usize) -> Option<()> {
        self.skip_value(depth, false)
    }

    fn skip_value(&mut self, depth: usize, in_range: bool) -> Option<()> {
        if depth > MAX_DEPTH {
            return None;
        }
        match self.peek()? {
            b'"' => self.string().map(drop),
            b'{' => self.object(|scan, _| scan.skip_value(depth + 1, in_range)),
            b'[' => {
                self.at += 1;
                self.items(b']', |scan| scan.skip_value(depth + 1, in_range))
            }
            b't' => self.word(b"true"),
            b'f' => self.word(b"false"),
            b'n' => self.word(b"null"),
            _ if in_range => self.scan_number::<true>().map(drop),
            _ => self.scan_number::<false>().map(drop),
        }
    }
}
