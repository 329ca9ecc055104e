//! Pulling chosen fields out of CDR-serialised ROS 2 messages: an
//! [`Extractor`] compiles a set of field paths against a [`MessageType`]
//! once, then decodes each message by walking its bytes to those fields,
//! passing over everything else by arithmetic where the layout allows and
//! stopping after the last field wanted. It never builds the whole message.
//!
//! The encodings are those rosbag2 records: the 4-byte encapsulation header,
//! then plain CDR (`00 01` little-endian, `00 00` big-endian, as Fast-DDS
//! and Cyclone DDS write with XCDR1) or plain XCDR2 (`00 07`, `00 06`), in
//! which 8-byte primitives align to 4 and every array or sequence of
//! non-primitive elements (strings, messages) starts with a 4-byte length
//! (DHEADER). Parameter lists and appendable or mutable XCDR2 are refused.
//! Alignment counts from the byte after the header. Strings are a `u32`
//! length that counts the trailing NUL, then the bytes (a length of 0 is
//! accepted as the empty string; invalid UTF-8 is replaced, not refused).
//! A `wstring` is a `u32` count of UTF-16 code units, then each unit as a
//! `u32`, as ROS 2's Fast-DDS type support writes it (Fast-CDR 2 on its own
//! would write 2 bytes a unit; the type support keeps the 4 of earlier
//! releases); rosbags cannot write one at all.
//! A message type with no fields is one byte on the wire (rosidl's
//! `structure_needs_at_least_one_member`).
//!
//! Messages are untrusted: every length is checked against the bytes left
//! before it is used, nothing is allocated from a declared length, recursion
//! is bounded by the type's depth, and every failure is a [`CdrError`]
//! naming the byte and the field; no input makes this module panic.

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::sync::Arc;

use super::definition::{Arity, FieldType, MAX_DEPTH, MAX_FIELDS, MessageType, too_many_fields};
use super::path::{LeafKind, PathError, Step};

/// One decoded value.
#[derive(Clone, Debug, PartialEq)]
pub enum Scalar {
    Bool(bool),
    /// `int8` to `int64`.
    Int(i64),
    /// `uint8` to `uint64`, `byte` and `char`.
    UInt(u64),
    /// `float32` (widened exactly) and `float64`.
    Float(f64),
    /// `string` and `wstring`.
    Str(String),
}

impl Scalar {
    /// The value as a number: booleans as 0 and 1, integers rounded to the
    /// nearest `f64`; `None` for strings.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Scalar::Bool(value) => Some(f64::from(u8::from(*value))),
            Scalar::Int(value) => Some(*value as f64),
            Scalar::UInt(value) => Some(*value as f64),
            Scalar::Float(value) => Some(*value),
            Scalar::Str(_) => None,
        }
    }
}

/// A message that cannot be decoded: the byte offset (from the start of
/// the message, header included) of what was being read, and what went
/// wrong there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CdrError {
    pub offset: usize,
    pub message: String,
}

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CdrError {}

/// Field paths compiled against one message type, ready to decode many
/// messages of it.
#[derive(Clone, Debug)]
pub struct Extractor {
    /// What to do with the top message's fields, in order, up to the last
    /// field wanted.
    ops: Vec<Op>,
    /// How to pass over whole messages of each type met, by [`TypeId`].
    types: Vec<TypeLayout>,
    /// The full field paths (`pose.covariance`) that errors name, by
    /// [`NameId`].
    names: Vec<String>,
    /// The number of paths, which is the length of each result.
    paths: usize,
}

/// An index into [`Extractor::types`].
type TypeId = usize;
/// An index into [`Extractor::names`].
type NameId = usize;

/// The two wire layouts, as indexes into [`Fixed::sizes`].
const CDR: usize = 0;
const XCDR2: usize = 1;

/// The alignment of 8-byte primitives in each layout.
const MAX_ALIGN: [usize; 2] = [8, 4];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Primitive {
    Bool,
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F32,
    F64,
}

impl Primitive {
    fn size(self) -> usize {
        match self {
            Primitive::Bool | Primitive::U8 | Primitive::I8 => 1,
            Primitive::U16 | Primitive::I16 => 2,
            Primitive::U32 | Primitive::I32 | Primitive::F32 => 4,
            Primitive::U64 | Primitive::I64 | Primitive::F64 => 8,
        }
    }
}

/// The type of a field's elements (or of the field, when single).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Element {
    Primitive(Primitive),
    String,
    WString,
    Message(TypeId),
}

impl Element {
    /// Whether XCDR2 puts a DHEADER before arrays and sequences of it.
    fn delimited(self) -> bool {
        !matches!(self, Element::Primitive(_))
    }

    /// The fewest bytes one element takes, to reject absurd counts early.
    fn min_size(self) -> usize {
        match self {
            Element::Primitive(primitive) => primitive.size(),
            Element::String | Element::WString => 4,
            Element::Message(_) => 1,
        }
    }
}

/// The bytes a stretch of fixed layout takes, by layout and by where it
/// starts (its offset from the header, mod 8): padding depends on both.
/// Saturates at `u64::MAX` for absurd array sizes, which then fail the
/// bounds check of any real message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Fixed {
    sizes: [[u64; 8]; 2],
}

/// How to pass over one field of a message.
#[derive(Clone, Debug)]
struct FieldLayout {
    /// The field's own name, for errors inside messages passed over whole.
    name: Box<str>,
    element: Element,
    arity: Arity,
    /// Set when the field's size depends only on where it starts.
    fixed: Option<Fixed>,
}

/// How to pass over a whole message of one type.
#[derive(Clone, Debug)]
struct TypeLayout {
    fields: Vec<FieldLayout>,
    fixed: Option<Fixed>,
    /// The fields it expands to, nested messages counted in full
    /// (saturating): whether the plan may flatten it.
    expanded: usize,
}

/// The most fields a skipped message of variable layout may expand to and
/// still be flattened into its parent's ops (so that its fixed parts join
/// the runs around it). A larger one is one [`Op::Skip`] of its shared
/// [`TypeLayout`]: the plan is a DAG of layouts, never the type's tree.
const FLATTEN_LIMIT: usize = 256;

/// One step of the compiled plan. Nested messages are flattened into
/// their parent's steps, so a plan is one list (per picked element).
#[derive(Clone, Debug)]
enum Op {
    /// Pass over a field no path wants, whose size depends on its content.
    Skip {
        layout: Box<FieldLayout>,
        name: NameId,
    },
    /// Pass over consecutive fields of fixed layout, by their joint size.
    SkipFixed(Box<FixedRun>),
    /// Decode a single scalar field into the results of `slots`.
    Read {
        value: Value,
        slots: Box<[u32]>,
        name: NameId,
    },
    /// An array or sequence some of whose elements are wanted.
    Elements(Box<Elements>),
}

/// Fields passed over together: the size of all, and each with its full
/// name, to find the one a short message ends in.
#[derive(Clone, Debug)]
struct FixedRun {
    fixed: Fixed,
    fields: Vec<(FieldLayout, NameId)>,
}

/// A scalar to decode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Value {
    Primitive(Primitive),
    String,
    WString,
}

#[derive(Clone, Debug)]
struct Elements {
    /// `Some(n)` for an array, `None` for a sequence (counted on the wire).
    length: Option<usize>,
    element: Element,
    /// In increasing order of index, one per index.
    picks: Vec<Pick>,
    /// Whether to pass over the elements after the last pick (a later
    /// field is wanted).
    finish: bool,
    name: NameId,
}

#[derive(Clone, Debug)]
struct Pick {
    index: usize,
    target: Target,
}

#[derive(Clone, Debug)]
enum Target {
    Read { value: Value, slots: Box<[u32]> },
    Enter(Vec<Op>),
}

impl Extractor {
    /// Compiles `paths` against `ty`. Each path must end at a scalar: a
    /// bool, integer, float or string field, or one element of an array or
    /// sequence of them. An index past the end of a fixed array or bounded
    /// sequence is an error here; past the end of an unbounded sequence it
    /// gives `None` for messages where the sequence is shorter.
    pub fn new(ty: &Arc<MessageType>, paths: &[Vec<Step>]) -> Result<Extractor, PathError> {
        check_shape(ty)?;
        for path in paths {
            check_scalar(ty, path)?;
        }
        let mut compiler = Compiler {
            types: Vec::new(),
            ids: HashMap::new(),
            names: Vec::new(),
        };
        let wants: Vec<Want<'_>> = paths
            .iter()
            .enumerate()
            .map(|(slot, path)| Want {
                rest: path,
                slot: u32::try_from(slot).unwrap_or(u32::MAX),
            })
            .collect();
        let mut ops = Vec::new();
        compiler.message(ty, wants, "", false, &mut ops);
        Ok(Extractor {
            ops,
            types: compiler.types,
            names: compiler.names,
            paths: paths.len(),
        })
    }

    /// Decodes one message (its CDR bytes, header included): one value per
    /// path, in the order of the paths, `None` where an index is past the
    /// end of a sequence in this message.
    pub fn extract(&self, data: &[u8]) -> Result<Vec<Option<Scalar>>, CdrError> {
        let (layout, big_endian) = encapsulation(data)?;
        let mut cursor = Cursor {
            body: &data[4..],
            position: 0,
            big_endian,
            layout,
            max_align: MAX_ALIGN[layout],
        };
        let mut values = Vec::with_capacity(self.paths);
        values.resize_with(self.paths, || None);
        self.run(&self.ops, &mut cursor, &mut values)
            .map_err(|fault| fault.into_error(data.len()))?;
        Ok(values)
    }

    fn run(
        &self,
        ops: &[Op],
        cursor: &mut Cursor<'_>,
        values: &mut [Option<Scalar>],
    ) -> Result<(), Box<Fault>> {
        for op in ops {
            match op {
                Op::SkipFixed(run) => {
                    let start = cursor.position;
                    let size = run.fixed.sizes[cursor.layout][start % 8];
                    if cursor.advance(size).is_err() {
                        // Cold: find the field the message ends in.
                        cursor.position = start;
                        for (layout, name) in &run.fields {
                            cursor
                                .skip_field(layout, &self.types, true)
                                .map_err(|fault| fault.named(&self.names[*name]))?;
                        }
                    }
                }
                Op::Skip { layout, name } => cursor
                    .skip_field(layout, &self.types, false)
                    .map_err(|fault| fault.named(&self.names[*name]))?,
                Op::Read { value, slots, name } => {
                    let scalar = cursor
                        .value(*value)
                        .map_err(|fault| fault.named(&self.names[*name]))?;
                    store(scalar, slots, values);
                }
                Op::Elements(elements) => self
                    .elements(elements, cursor, values)
                    .map_err(|fault| fault.named(&self.names[elements.name]))?,
            }
        }
        Ok(())
    }

    /// Decodes the picked elements of an array or sequence. Errors are
    /// relative to the field (the caller adds its name), except inside
    /// picked messages, whose ops name their fields in full.
    fn elements(
        &self,
        elements: &Elements,
        cursor: &mut Cursor<'_>,
        values: &mut [Option<Scalar>],
    ) -> Result<(), Box<Fault>> {
        let end = if cursor.layout == XCDR2 && elements.element.delimited() {
            let length = cursor.u32()? as usize;
            Some(cursor.check(length)?)
        } else {
            None
        };
        let count = match elements.length {
            Some(length) => length,
            None => {
                let count = cursor.u32()? as usize;
                cursor.check_count(count, elements.element)?;
                count
            }
        };
        if let Element::Primitive(primitive) = elements.element {
            if count == 0 {
                return Ok(());
            }
            cursor.align(primitive.size().min(cursor.max_align))?;
            let start = cursor.position;
            for pick in &elements.picks {
                if pick.index >= count {
                    break;
                }
                let Target::Read { slots, .. } = &pick.target else {
                    continue;
                };
                cursor.position = start;
                let scalar = cursor
                    .advance((pick.index as u64).saturating_mul(primitive.size() as u64))
                    .and_then(|()| cursor.primitive(primitive))
                    .map_err(|fault| fault.within(&format!("[{}]", pick.index)))?;
                store(scalar, slots, values);
            }
            cursor.position = start;
            if elements.finish {
                cursor.advance((count as u64).saturating_mul(primitive.size() as u64))?;
            }
            return Ok(());
        }
        let mut next = 0;
        for pick in &elements.picks {
            if pick.index >= count {
                break;
            }
            self.skip_elements(elements.element, next, pick.index, cursor)?;
            match &pick.target {
                Target::Read { value, slots } => {
                    let scalar = cursor
                        .value(*value)
                        .map_err(|fault| fault.within(&format!("[{}]", pick.index)))?;
                    store(scalar, slots, values);
                }
                Target::Enter(ops) => self.run(ops, cursor, values)?,
            }
            next = pick.index + 1;
        }
        if elements.finish {
            match end {
                Some(end) => cursor.position = end,
                None => self.skip_elements(elements.element, next, count, cursor)?,
            }
        }
        Ok(())
    }

    /// Passes over elements `from..to` (non-primitive).
    fn skip_elements(
        &self,
        element: Element,
        from: usize,
        to: usize,
        cursor: &mut Cursor<'_>,
    ) -> Result<(), Box<Fault>> {
        if from >= to {
            return Ok(());
        }
        if let Element::Message(ty) = element
            && let Some(fixed) = &self.types[ty].fixed
        {
            let size = repeat(
                &fixed.sizes[cursor.layout],
                cursor.position as u64,
                to - from,
            );
            return cursor.advance(size);
        }
        for index in from..to {
            cursor
                .skip_one(element, &self.types, false)
                .map_err(|fault| fault.within(&format!("[{index}]")))?;
        }
        Ok(())
    }
}

/// Puts one decoded value into every result that wants it.
#[inline]
fn store(scalar: Scalar, slots: &[u32], values: &mut [Option<Scalar>]) {
    if let [slot] = slots {
        // The common case: one path wants the value.
        if let Some(value) = values.get_mut(*slot as usize) {
            *value = Some(scalar);
        }
    } else if let Some((last, rest)) = slots.split_last() {
        for slot in rest {
            if let Some(value) = values.get_mut(*slot as usize) {
                *value = Some(scalar.clone());
            }
        }
        if let Some(value) = values.get_mut(*last as usize) {
            *value = Some(scalar);
        }
    }
}

/// Reads the encapsulation header: the layout and the byte order.
fn encapsulation(data: &[u8]) -> Result<(usize, bool), CdrError> {
    let Some(&[first, kind, _, _]) = data.get(..4) else {
        return Err(CdrError {
            offset: 0,
            message: format!(
                "message of {} bytes is shorter than the 4-byte CDR header",
                data.len()
            ),
        });
    };
    let what = match (first, kind) {
        (0, 0x00) => return Ok((CDR, true)),
        (0, 0x01) => return Ok((CDR, false)),
        (0, 0x06) => return Ok((XCDR2, true)),
        (0, 0x07) => return Ok((XCDR2, false)),
        (0, 0x02 | 0x03) => "parameter-list CDR",
        (0, 0x08 | 0x09) => "delimited XCDR2, for appendable types",
        (0, 0x0a | 0x0b) => "parameter-list XCDR2, for mutable types",
        _ => "not a known encapsulation",
    };
    Err(CdrError {
        offset: 0,
        message: format!(
            "encapsulation header {first:02x} {kind:02x} is not supported ({what}); expected 00 01 or 00 00 (CDR), or 00 07 or 00 06 (XCDR2)"
        ),
    })
}

/// A problem met while decoding, before it is turned into a [`CdrError`]:
/// where, what, and the path to the field (innermost part first).
#[derive(Debug)]
struct Fault {
    /// Into the body (after the header).
    position: usize,
    problem: Problem,
    /// Parts of the field's path, innermost first.
    path: Vec<String>,
    /// Whether `path` reaches the top message: an op named the field in
    /// full, and the ops around it add nothing.
    named: bool,
}

#[derive(Debug)]
enum Problem {
    /// `needed` bytes from `position`, past the end.
    Ends { needed: u64 },
    /// A count of elements that the bytes left cannot hold.
    TooMany { count: usize, left: usize },
    /// A bool that is neither 0 nor 1.
    Bool(u8),
}

impl Fault {
    /// Adds the part of the path (a field name, an `[index]`) that holds
    /// where the fault is.
    fn within(mut self: Box<Fault>, part: &str) -> Box<Fault> {
        if !self.named {
            self.path.push(part.to_owned());
        }
        self
    }

    /// Adds the full path from the top message.
    fn named(self: Box<Fault>, full: &str) -> Box<Fault> {
        let mut this = self.within(full);
        this.named = true;
        this
    }

    fn into_error(self, length: usize) -> CdrError {
        let mut field = String::new();
        for part in self.path.iter().rev() {
            if !field.is_empty() && !part.starts_with('[') {
                field.push('.');
            }
            field.push_str(part);
        }
        let offset = self.position.saturating_add(4);
        let message = match self.problem {
            Problem::Ends { needed } => format!(
                "message ends at byte {length} inside field `{field}`: {needed} bytes needed from byte {offset}"
            ),
            Problem::TooMany { count, left } => format!(
                "field `{field}` declares {count} elements at byte {offset}, more than the {left} bytes left can hold"
            ),
            Problem::Bool(byte) => {
                format!("field `{field}` at byte {offset} is a bool of {byte}, not 0 or 1")
            }
        };
        CdrError { offset, message }
    }
}

/// A position in one message's body.
struct Cursor<'a> {
    /// The bytes after the encapsulation header, from which alignment
    /// counts.
    body: &'a [u8],
    position: usize,
    big_endian: bool,
    /// [`CDR`] or [`XCDR2`].
    layout: usize,
    /// The alignment of 8-byte primitives in `layout`.
    max_align: usize,
}

impl<'a> Cursor<'a> {
    /// Faults are boxed: they are rare, and a small `Err` keeps every
    /// `Result` of the decoder in registers.
    #[cold]
    fn fault(&self, problem: Problem) -> Box<Fault> {
        Box::new(Fault {
            position: self.position,
            problem,
            path: Vec::new(),
            named: false,
        })
    }

    fn left(&self) -> usize {
        self.body.len().saturating_sub(self.position)
    }

    /// The position `length` bytes on, if the message has them.
    fn check(&self, length: usize) -> Result<usize, Box<Fault>> {
        if length > self.left() {
            return Err(self.fault(Problem::Ends {
                needed: length as u64,
            }));
        }
        Ok(self.position + length)
    }

    #[inline]
    fn advance(&mut self, length: u64) -> Result<(), Box<Fault>> {
        if length > self.left() as u64 {
            return Err(self.fault(Problem::Ends { needed: length }));
        }
        self.position += length as usize;
        Ok(())
    }

    #[inline]
    fn align(&mut self, alignment: usize) -> Result<(), Box<Fault>> {
        // Alignments are powers of two: a mask, not a division.
        let padding = self.position.wrapping_neg() & (alignment - 1);
        self.advance(padding as u64)
    }

    /// `size` bytes at the next multiple of `alignment`.
    #[inline]
    fn take(&mut self, alignment: usize, size: usize) -> Result<&'a [u8], Box<Fault>> {
        // Alignments are powers of two: a mask, not a division.
        let padding = self.position.wrapping_neg() & (alignment - 1);
        let start = self.position + padding;
        if padding + size > self.left() {
            // Past the end, so that the error says where the value starts.
            self.position = start;
            return Err(self.fault(Problem::Ends {
                needed: size as u64,
            }));
        }
        self.position = start + size;
        Ok(&self.body[start..start + size])
    }

    /// The next `N` bytes at the next multiple of their size (at most
    /// the layout's largest alignment).
    #[inline]
    fn array<const N: usize>(&mut self) -> Result<[u8; N], Box<Fault>> {
        let alignment = N.min(self.max_align);
        let start = self.position + (self.position.wrapping_neg() & (alignment - 1));
        match self
            .body
            .get(start..)
            .and_then(|rest| rest.first_chunk::<N>())
        {
            Some(array) => {
                self.position = start + N;
                Ok(*array)
            }
            None => {
                // Past the end, so that the error says where the value starts.
                self.position = start;
                Err(self.fault(Problem::Ends { needed: N as u64 }))
            }
        }
    }

    #[inline]
    fn u8(&mut self) -> Result<u8, Box<Fault>> {
        self.array::<1>().map(|[byte]| byte)
    }

    #[inline]
    fn u16(&mut self) -> Result<u16, Box<Fault>> {
        let bytes = self.array::<2>()?;
        Ok(if self.big_endian {
            u16::from_be_bytes(bytes)
        } else {
            u16::from_le_bytes(bytes)
        })
    }

    #[inline]
    fn u32(&mut self) -> Result<u32, Box<Fault>> {
        let bytes = self.array::<4>()?;
        Ok(if self.big_endian {
            u32::from_be_bytes(bytes)
        } else {
            u32::from_le_bytes(bytes)
        })
    }

    #[inline]
    fn u64(&mut self) -> Result<u64, Box<Fault>> {
        let bytes = self.array::<8>()?;
        Ok(if self.big_endian {
            u64::from_be_bytes(bytes)
        } else {
            u64::from_le_bytes(bytes)
        })
    }

    /// Rejects a count of elements that cannot fit in the bytes left.
    fn check_count(&self, count: usize, element: Element) -> Result<(), Box<Fault>> {
        let left = self.left();
        if count > left / element.min_size() {
            return Err(self.fault(Problem::TooMany { count, left }));
        }
        Ok(())
    }

    #[inline]
    fn primitive(&mut self, primitive: Primitive) -> Result<Scalar, Box<Fault>> {
        // The casts reinterpret the bits of a value of the same width.
        Ok(match primitive {
            Primitive::Bool => {
                let start = self.position;
                match self.u8()? {
                    0 => Scalar::Bool(false),
                    1 => Scalar::Bool(true),
                    byte => {
                        self.position = start;
                        return Err(self.fault(Problem::Bool(byte)));
                    }
                }
            }
            Primitive::U8 => Scalar::UInt(u64::from(self.u8()?)),
            Primitive::I8 => Scalar::Int(i64::from(self.u8()? as i8)),
            Primitive::U16 => Scalar::UInt(u64::from(self.u16()?)),
            Primitive::I16 => Scalar::Int(i64::from(self.u16()? as i16)),
            Primitive::U32 => Scalar::UInt(u64::from(self.u32()?)),
            Primitive::I32 => Scalar::Int(i64::from(self.u32()? as i32)),
            Primitive::U64 => Scalar::UInt(self.u64()?),
            Primitive::I64 => Scalar::Int(self.u64()? as i64),
            Primitive::F32 => Scalar::Float(f64::from(f32::from_bits(self.u32()?))),
            Primitive::F64 => Scalar::Float(f64::from_bits(self.u64()?)),
        })
    }

    #[inline]
    fn value(&mut self, value: Value) -> Result<Scalar, Box<Fault>> {
        match value {
            Value::Primitive(primitive) => self.primitive(primitive),
            Value::String => {
                let length = self.u32()? as usize;
                let bytes = self.take(1, length)?;
                let text = bytes.strip_suffix(&[0]).unwrap_or(bytes);
                Ok(Scalar::Str(String::from_utf8_lossy(text).into_owned()))
            }
            Value::WString => {
                let units = self.u32()? as usize;
                let length = units.saturating_mul(4);
                let bytes = self.take(4, length)?;
                let big_endian = self.big_endian;
                let units = bytes.chunks_exact(4).map(|unit| {
                    let unit: [u8; 4] = [unit[0], unit[1], unit[2], unit[3]];
                    let unit = if big_endian {
                        u32::from_be_bytes(unit)
                    } else {
                        u32::from_le_bytes(unit)
                    };
                    // A unit beyond 16 bits is no UTF-16: let it decode as
                    // a replacement character.
                    u16::try_from(unit).unwrap_or(0xDC00)
                });
                Ok(Scalar::Str(
                    char::decode_utf16(units)
                        .map(|c| c.unwrap_or(char::REPLACEMENT_CHARACTER))
                        .collect(),
                ))
            }
        }
    }

    /// Passes over one string (or wide string).
    fn skip_string(&mut self, wide: bool) -> Result<(), Box<Fault>> {
        let length = self.u32()? as u64;
        self.advance(if wide { length * 4 } else { length })
    }

    /// Passes over one element of a non-primitive type.
    fn skip_one(
        &mut self,
        element: Element,
        types: &[TypeLayout],
        precise: bool,
    ) -> Result<(), Box<Fault>> {
        match element {
            Element::Primitive(primitive) => {
                self.take(primitive.size().min(self.max_align), primitive.size())?;
                Ok(())
            }
            Element::String => self.skip_string(false),
            Element::WString => self.skip_string(true),
            Element::Message(ty) => self.skip_message(ty, types, precise),
        }
    }

    fn skip_message(
        &mut self,
        ty: TypeId,
        types: &[TypeLayout],
        precise: bool,
    ) -> Result<(), Box<Fault>> {
        let layout = &types[ty];
        if let Some(fixed) = layout.fixed.as_ref().filter(|_| !precise) {
            return self.advance(fixed.sizes[self.layout][self.position % 8]);
        }
        if layout.fields.is_empty() {
            // A message with no fields is one byte on the wire.
            return self.advance(1);
        }
        for field in &layout.fields {
            self.skip_field(field, types, precise)
                .map_err(|fault| fault.within(&field.name))?;
        }
        Ok(())
    }

    /// Passes over a whole field. `precise`: step through fixed layouts
    /// field by field instead of by their sizes, to find the field that a
    /// message ends in.
    fn skip_field(
        &mut self,
        field: &FieldLayout,
        types: &[TypeLayout],
        precise: bool,
    ) -> Result<(), Box<Fault>> {
        if let Some(fixed) = field.fixed.as_ref().filter(|_| !precise) {
            let start = self.position;
            return self
                .advance(fixed.sizes[self.layout][start % 8])
                .map_err(|fault| {
                    // Cold: find which field inside the message ends first.
                    self.position = start;
                    self.skip_field(field, types, true).err().unwrap_or(fault)
                });
        }
        let count = match field.arity {
            Arity::Single => return self.skip_one(field.element, types, precise),
            _ if self.layout == XCDR2 && field.element.delimited() => {
                let length = self.u32()?;
                return self.advance(u64::from(length));
            }
            Arity::Array(length) => length,
            Arity::Sequence { .. } => {
                let count = self.u32()? as usize;
                self.check_count(count, field.element)?;
                count
            }
        };
        match field.element {
            Element::Primitive(primitive) => {
                if count > 0 {
                    self.align(primitive.size().min(self.max_align))?;
                    self.advance((count as u64).saturating_mul(primitive.size() as u64))?;
                }
                Ok(())
            }
            Element::Message(ty) if !precise && types[ty].fixed.is_some() => {
                let sizes = types[ty]
                    .fixed
                    .as_ref()
                    .map_or([0; 8], |f| f.sizes[self.layout]);
                self.advance(repeat(&sizes, self.position as u64, count))
            }
            element => {
                for index in 0..count {
                    self.skip_one(element, types, precise)
                        .map_err(|fault| fault.within(&format!("[{index}]")))?;
                }
                Ok(())
            }
        }
    }
}

/// The bytes `count` consecutive elements take from `start`, each taking
/// `sizes[position % 8]`. The offsets mod 8 repeat within 8 elements, so
/// this is a few steps for any count.
fn repeat(sizes: &[u64; 8], start: u64, count: usize) -> u64 {
    let count = count as u64;
    let mut seen: [Option<(u64, u64)>; 8] = [None; 8];
    let mut phase = (start % 8) as usize;
    let mut total: u64 = 0;
    let mut done: u64 = 0;
    while done < count {
        if let Some((done_then, total_then)) = seen[phase] {
            let period = done - done_then;
            let per_period = total - total_then;
            let periods = (count - done) / period;
            total = total.saturating_add(per_period.saturating_mul(periods));
            done += periods * period;
            // The rest, fewer than a period.
            while done < count {
                let size = sizes[phase];
                total = total.saturating_add(size);
                phase = ((phase as u64 + size % 8) % 8) as usize;
                done += 1;
            }
            return total;
        }
        seen[phase] = Some((done, total));
        let size = sizes[phase];
        total = total.saturating_add(size);
        phase = ((phase as u64 + size % 8) % 8) as usize;
        done += 1;
    }
    total
}

/// A path still to compile: the steps left and its result slot.
#[derive(Clone, Copy)]
struct Want<'p> {
    rest: &'p [Step],
    slot: u32,
}

/// The private context of [`Extractor::new`].
struct Compiler {
    types: Vec<TypeLayout>,
    /// Types already laid out, by the address of their shared definition.
    ids: HashMap<*const MessageType, TypeId>,
    names: Vec<String>,
}

impl Compiler {
    fn name(&mut self, name: String) -> NameId {
        self.names.push(name);
        self.names.len() - 1
    }

    /// Appends the ops for a message of which `wants` are wanted.
    /// `finish`: whether to pass over the fields after the last wanted one
    /// (something after this message is wanted too).
    fn message(
        &mut self,
        ty: &Arc<MessageType>,
        wants: Vec<Want<'_>>,
        prefix: &str,
        finish: bool,
        ops: &mut Vec<Op>,
    ) {
        let mut by_field: BTreeMap<usize, Vec<Want<'_>>> = BTreeMap::new();
        for want in wants {
            let Some((Step::Field(name), rest)) = want.rest.split_first() else {
                continue;
            };
            if let Some(index) = ty.fields.iter().position(|field| field.name == *name) {
                by_field.entry(index).or_default().push(Want {
                    rest,
                    slot: want.slot,
                });
            }
        }
        let last = by_field.keys().next_back().copied();
        for (index, field) in ty.fields.iter().enumerate() {
            if !finish && last.is_none_or(|last| index > last) {
                break;
            }
            let name = join(prefix, &field.name);
            let layout = self.field_layout(field);
            match by_field.remove(&index) {
                None => self.skip(layout, name, ops),
                Some(wants) => {
                    let finish_field = finish || last.is_some_and(|last| index < last);
                    self.field(field, layout, wants, name, finish_field, ops);
                }
            }
        }
    }

    /// Appends the ops that pass over a field no path wants: fixed layouts
    /// join the run before them, and a single message of variable layout
    /// is passed over field by field, so that its fixed parts join too.
    fn skip(&mut self, layout: FieldLayout, name: String, ops: &mut Vec<Op>) {
        if let Some(fixed) = layout.fixed {
            let name = self.name(name);
            if let Some(Op::SkipFixed(run)) = ops.last_mut() {
                run.fixed = run.fixed.then(&fixed);
                run.fields.push((layout, name));
            } else {
                ops.push(Op::SkipFixed(Box::new(FixedRun {
                    fixed,
                    fields: vec![(layout, name)],
                })));
            }
            return;
        }
        if let (Arity::Single, Element::Message(ty)) = (layout.arity, layout.element)
            && self.types[ty].expanded <= FLATTEN_LIMIT
        {
            for field in self.types[ty].fields.clone() {
                let field_name = join(&name, &field.name);
                self.skip(field, field_name, ops);
            }
            return;
        }
        let name = self.name(name);
        ops.push(Op::Skip {
            layout: Box::new(layout),
            name,
        });
    }

    fn field(
        &mut self,
        field: &super::definition::Field,
        layout: FieldLayout,
        wants: Vec<Want<'_>>,
        name: String,
        finish: bool,
        ops: &mut Vec<Op>,
    ) {
        if field.arity == Arity::Single {
            match &field.ty {
                FieldType::Message(nested) => self.message(nested, wants, &name, finish, ops),
                ty => {
                    let name = self.name(name);
                    ops.push(Op::Read {
                        value: value_of(ty),
                        slots: wants.iter().map(|want| want.slot).collect(),
                        name,
                    });
                }
            }
            return;
        }
        let mut by_index: BTreeMap<usize, Vec<Want<'_>>> = BTreeMap::new();
        for want in wants {
            if let Some((Step::Index(index), rest)) = want.rest.split_first() {
                by_index.entry(*index).or_default().push(Want {
                    rest,
                    slot: want.slot,
                });
            }
        }
        let last = by_index.keys().next_back().copied();
        let picks = by_index
            .into_iter()
            .map(|(index, wants)| {
                let target = match &field.ty {
                    FieldType::Message(nested) => {
                        let finish_element = finish || Some(index) != last;
                        let mut element_ops = Vec::new();
                        self.message(
                            nested,
                            wants,
                            &format!("{name}[{index}]"),
                            finish_element,
                            &mut element_ops,
                        );
                        Target::Enter(element_ops)
                    }
                    ty => Target::Read {
                        value: value_of(ty),
                        slots: wants.iter().map(|want| want.slot).collect(),
                    },
                };
                Pick { index, target }
            })
            .collect();
        let name = self.name(name);
        ops.push(Op::Elements(Box::new(Elements {
            length: match field.arity {
                Arity::Array(length) => Some(length),
                _ => None,
            },
            element: layout.element,
            picks,
            finish,
            name,
        })));
    }

    fn type_id(&mut self, ty: &Arc<MessageType>) -> TypeId {
        let key = Arc::as_ptr(ty);
        if let Some(id) = self.ids.get(&key) {
            return *id;
        }
        let fields: Vec<FieldLayout> = ty
            .fields
            .iter()
            .map(|field| self.field_layout(field))
            .collect();
        let expanded = fields.iter().fold(0usize, |total, field| {
            let nested = match field.element {
                Element::Message(nested) => self.types[nested].expanded,
                _ => 0,
            };
            total.saturating_add(1).saturating_add(nested)
        });
        let fixed = if fields.is_empty() {
            Some(primitive_fixed(Primitive::U8, 1))
        } else if fields.iter().all(|field| field.fixed.is_some()) {
            let mut sizes = [[0u64; 8]; 2];
            for (layout, row) in sizes.iter_mut().enumerate() {
                for (start, size) in row.iter_mut().enumerate() {
                    let mut position = start as u64;
                    for field in &fields {
                        let field_size = field
                            .fixed
                            .as_ref()
                            .map_or(0, |fixed| fixed.sizes[layout][(position % 8) as usize]);
                        position = position.saturating_add(field_size);
                    }
                    *size = position - start as u64;
                }
            }
            Some(Fixed { sizes })
        } else {
            None
        };
        self.types.push(TypeLayout {
            fields,
            fixed,
            expanded,
        });
        let id = self.types.len() - 1;
        self.ids.insert(key, id);
        id
    }

    fn field_layout(&mut self, field: &super::definition::Field) -> FieldLayout {
        let element = match &field.ty {
            FieldType::Message(nested) => Element::Message(self.type_id(nested)),
            FieldType::String { .. } => Element::String,
            FieldType::WString { .. } => Element::WString,
            ty => match value_of(ty) {
                Value::Primitive(primitive) => Element::Primitive(primitive),
                Value::String => Element::String,
                Value::WString => Element::WString,
            },
        };
        let fixed = match (field.arity, element) {
            (Arity::Sequence { .. }, _) | (_, Element::String | Element::WString) => None,
            (Arity::Single, Element::Primitive(primitive)) => Some(primitive_fixed(primitive, 1)),
            (Arity::Array(length), Element::Primitive(primitive)) => {
                Some(primitive_fixed(primitive, length))
            }
            (Arity::Single, Element::Message(ty)) => self.types[ty].fixed,
            (Arity::Array(length), Element::Message(ty)) => self.types[ty].fixed.map(|fixed| {
                let mut sizes = [[0u64; 8]; 2];
                for (layout, row) in sizes.iter_mut().enumerate() {
                    for (start, size) in row.iter_mut().enumerate() {
                        // XCDR2 puts a DHEADER (an aligned u32) before arrays
                        // of messages.
                        let header = if layout == XCDR2 {
                            padding(start, 4) + 4
                        } else {
                            0
                        };
                        *size = header.saturating_add(repeat(
                            &fixed.sizes[layout],
                            start as u64 + header,
                            length,
                        ));
                    }
                }
                Fixed { sizes }
            }),
        };
        FieldLayout {
            name: field.name.as_str().into(),
            element,
            arity: field.arity,
            fixed,
        }
    }
}

/// `prefix.name`, or `name` at the top.
fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_owned()
    } else {
        format!("{prefix}.{name}")
    }
}

impl Fixed {
    /// The sizes of this stretch followed by `next`.
    fn then(&self, next: &Fixed) -> Fixed {
        let mut sizes = [[0u64; 8]; 2];
        for (layout, row) in sizes.iter_mut().enumerate() {
            for (start, size) in row.iter_mut().enumerate() {
                let first = self.sizes[layout][start];
                let after = ((start as u64).wrapping_add(first) % 8) as usize;
                *size = first.saturating_add(next.sizes[layout][after]);
            }
        }
        Fixed { sizes }
    }
}

/// The padding before an item of `alignment` at offset `start`.
fn padding(start: usize, alignment: usize) -> u64 {
    (start.wrapping_neg() & (alignment - 1)) as u64
}

/// The sizes of `length` primitives in a row (an array, or one).
fn primitive_fixed(primitive: Primitive, length: usize) -> Fixed {
    let mut sizes = [[0u64; 8]; 2];
    for (layout, row) in sizes.iter_mut().enumerate() {
        let alignment = primitive.size().min(MAX_ALIGN[layout]);
        for (start, size) in row.iter_mut().enumerate() {
            *size = padding(start, alignment)
                .saturating_add((length as u64).saturating_mul(primitive.size() as u64));
        }
    }
    Fixed { sizes }
}

/// The scalar to decode for a field type that is not a message.
fn value_of(ty: &FieldType) -> Value {
    Value::Primitive(match ty {
        FieldType::Bool => Primitive::Bool,
        FieldType::Byte | FieldType::Char | FieldType::UInt8 => Primitive::U8,
        FieldType::Int8 => Primitive::I8,
        FieldType::Int16 => Primitive::I16,
        FieldType::UInt16 => Primitive::U16,
        FieldType::Int32 => Primitive::I32,
        FieldType::UInt32 => Primitive::U32,
        FieldType::Int64 => Primitive::I64,
        FieldType::UInt64 => Primitive::U64,
        FieldType::Float32 => Primitive::F32,
        FieldType::Float64 => Primitive::F64,
        FieldType::String { .. } => return Value::String,
        FieldType::WString { .. } => return Value::WString,
        // Messages are entered, never read as one value; a byte keeps this
        // total.
        FieldType::Message(_) => Primitive::U8,
    })
}

/// Rejects types nested deeper than [`MAX_DEPTH`] or expanding to more
/// than [`MAX_FIELDS`] fields (possible only for a type built by hand:
/// [`super::Definitions::resolve`] refuses both), which bounds the
/// decoder's recursion and the plan's size.
fn check_shape(ty: &Arc<MessageType>) -> Result<(), PathError> {
    /// Per type met: how deep it nests below itself, and its fields.
    type Known = HashMap<*const MessageType, (usize, usize)>;
    fn shape(ty: &Arc<MessageType>, level: usize, known: &mut Known) -> (usize, usize) {
        if level > MAX_DEPTH {
            return (level, 0);
        }
        if let Some(&(below, size)) = known.get(&Arc::as_ptr(ty)) {
            return (level + below, size);
        }
        let mut deepest = level;
        let mut size = 0usize;
        for field in &ty.fields {
            size = size.saturating_add(1);
            if let FieldType::Message(nested) = &field.ty {
                let (depth, nested_size) = shape(nested, level + 1, known);
                if depth > MAX_DEPTH {
                    return (depth, 0);
                }
                deepest = deepest.max(depth);
                size = size.saturating_add(nested_size);
            }
        }
        if deepest <= MAX_DEPTH {
            known.insert(Arc::as_ptr(ty), (deepest - level, size));
        }
        (deepest, size)
    }
    let (depth, size) = shape(ty, 0, &mut HashMap::new());
    if depth > MAX_DEPTH {
        return Err(PathError {
            step: 0,
            message: format!("{} nests types deeper than {MAX_DEPTH} levels", ty.name),
        });
    }
    if size > MAX_FIELDS {
        return Err(PathError {
            step: 0,
            message: too_many_fields(&ty.name),
        });
    }
    Ok(())
}

/// Rejects a path that does not end at one scalar.
fn check_scalar(ty: &MessageType, path: &[Step]) -> Result<(), PathError> {
    let kind = ty.leaf(path)?;
    let last = path.len().saturating_sub(1);
    let field = path
        .iter()
        .rev()
        .find_map(|step| match step {
            Step::Field(name) => Some(name.as_str()),
            Step::Index(_) => None,
        })
        .unwrap_or_default();
    let message = match kind {
        LeafKind::Bool | LeafKind::Integer | LeafKind::Float | LeafKind::String => return Ok(()),
        LeafKind::Message(_) if path.is_empty() => {
            "an empty path names the whole message, not one value".to_owned()
        }
        LeafKind::Message(message) => {
            let fields: Vec<String> = message
                .fields
                .iter()
                .map(|field| format!("`{}`", field.name))
                .collect();
            if fields.is_empty() {
                format!("`{field}` is a {} with no fields to pick", message.name)
            } else {
                format!(
                    "`{field}` is a {}, not one value; pick one of its fields: {}",
                    message.name,
                    fields.join(", ")
                )
            }
        }
        LeafKind::Array => format!("`{field}` is an array; pick one element (`{field}[0]`)"),
    };
    Err(PathError {
        step: last,
        message,
    })
}

#[cfg(test)]
mod tests {
    use expect_test::{Expect, expect};

    use super::super::definition::Definitions;
    use super::super::path::parse_field_path;
    use super::*;

    fn resolve(name: &str, schema: &str) -> Arc<MessageType> {
        let mut definitions = Definitions::new();
        definitions
            .add_schema(name, "ros2msg", schema)
            .expect("reads");
        definitions.resolve(name).expect("resolves")
    }

    fn odometry() -> Arc<MessageType> {
        resolve(
            "nav_msgs/msg/Odometry",
            include_str!("testdata/nav_msgs_Odometry.ros2msg"),
        )
    }

    fn extractor(ty: &Arc<MessageType>, paths: &[&str]) -> Extractor {
        let paths: Vec<Vec<Step>> = paths
            .iter()
            .map(|path| parse_field_path(path).expect("parses"))
            .collect();
        Extractor::new(ty, &paths).expect("compiles")
    }

    /// Decodes `data` for `paths`, printing `path = value` lines or the
    /// error.
    fn check(ty: &Arc<MessageType>, paths: &[&str], data: &[u8], expect: Expect) {
        let extractor = extractor(ty, paths);
        let actual = match extractor.extract(data) {
            Ok(values) => paths
                .iter()
                .zip(values)
                .map(|(path, value)| match value {
                    Some(value) => format!("{path} = {value:?}\n"),
                    None => format!("{path} = none\n"),
                })
                .collect(),
            Err(error) => format!("error at {}: {}", error.offset, error.message),
        };
        expect.assert_eq(&actual);
    }

    /// Both byte orders of a fixture decode to the same values.
    fn check_both(ty: &Arc<MessageType>, paths: &[&str], le: &[u8], be: &[u8], expect: Expect) {
        let extractor = extractor(ty, paths);
        assert_eq!(
            extractor.extract(le).expect("little-endian decodes"),
            extractor.extract(be).expect("big-endian decodes"),
        );
        check(ty, paths, le, expect);
    }

    const ODOMETRY_LE: &[u8] = include_bytes!("testdata/odometry_le.cdr");
    const ODOMETRY_BE: &[u8] = include_bytes!("testdata/odometry_be.cdr");
    const MIXED_LE: &[u8] = include_bytes!("testdata/mixed_le.cdr");
    const MIXED_BE: &[u8] = include_bytes!("testdata/mixed_be.cdr");

    /// The Mixed type of `testdata/make_fixtures.py`.
    fn mixed() -> Arc<MessageType> {
        resolve(
            "srtr_test/msg/Mixed",
            "bool flag\nint8 small\nuint16 medium\nfloat64[] values\nstring[] names\n\
             string<=8 short_name\ngeometry_msgs/Point[] points\nint32[3] triple\n\
             uint8[] bytes\nint64 big\nfloat32 last\n\
             ===\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n",
        )
    }

    #[test]
    fn decodes_the_small_std_msgs() {
        /// A type, its schema, its fixture in both byte orders.
        type Case = (
            &'static str,
            &'static str,
            &'static [u8],
            &'static [u8],
            Expect,
        );
        let cases: [Case; 4] = [
            (
                "std_msgs/msg/String",
                include_str!("testdata/std_msgs_String.ros2msg"),
                include_bytes!("testdata/string_le.cdr"),
                include_bytes!("testdata/string_be.cdr"),
                expect![[r#"
                    data = Str("hello, world")
                "#]],
            ),
            (
                "std_msgs/msg/Float64",
                include_str!("testdata/std_msgs_Float64.ros2msg"),
                include_bytes!("testdata/float64_le.cdr"),
                include_bytes!("testdata/float64_be.cdr"),
                expect![[r#"
                    data = Float(-1e-300)
                "#]],
            ),
            (
                "std_msgs/msg/Bool",
                include_str!("testdata/std_msgs_Bool.ros2msg"),
                include_bytes!("testdata/bool_le.cdr"),
                include_bytes!("testdata/bool_be.cdr"),
                expect![[r#"
                    data = Bool(true)
                "#]],
            ),
            (
                "std_msgs/msg/Int32",
                include_str!("testdata/std_msgs_Int32.ros2msg"),
                include_bytes!("testdata/int32_le.cdr"),
                include_bytes!("testdata/int32_be.cdr"),
                expect![[r#"
                    data = Int(-123456)
                "#]],
            ),
        ];
        for (name, schema, le, be, expect) in cases {
            check_both(&resolve(name, schema), &["data"], le, be, expect);
        }
    }

    #[test]
    fn decodes_stamped_types() {
        let point_stamped = resolve(
            "geometry_msgs/msg/PointStamped",
            include_str!("testdata/geometry_msgs_PointStamped.ros2msg"),
        );
        check_both(
            &point_stamped,
            &[
                "header.stamp.sec",
                "header.stamp.nanosec",
                "header.frame_id",
                "point.x",
                "point.y",
                "point.z",
            ],
            include_bytes!("testdata/point_stamped_le.cdr"),
            include_bytes!("testdata/point_stamped_be.cdr"),
            expect![[r#"
                header.stamp.sec = Int(1700000000)
                header.stamp.nanosec = UInt(123456789)
                header.frame_id = Str("map")
                point.x = Float(1.0)
                point.y = Float(2.0)
                point.z = Float(3.0)
            "#]],
        );
        let pose_stamped = resolve(
            "geometry_msgs/msg/PoseStamped",
            include_str!("testdata/geometry_msgs_PoseStamped.ros2msg"),
        );
        check_both(
            &pose_stamped,
            &["pose.orientation.w", "header.frame_id", "pose.position.y"],
            include_bytes!("testdata/pose_stamped_le.cdr"),
            include_bytes!("testdata/pose_stamped_be.cdr"),
            expect![[r#"
                pose.orientation.w = Float(1.0)
                header.frame_id = Str("")
                pose.position.y = Float(5.5)
            "#]],
        );
    }

    #[test]
    fn decodes_odometry() {
        check_both(
            &odometry(),
            &[
                "header.stamp.sec",
                "header.frame_id",
                "child_frame_id",
                "pose.pose.position.x",
                "pose.pose.position.y",
                "pose.pose.orientation.z",
                "pose.covariance[0]",
                "pose.covariance[35]",
                "twist.twist.linear.x",
                "twist.twist.angular.z",
                "twist.covariance[7]",
                "pose.pose.position.x",
            ],
            ODOMETRY_LE,
            ODOMETRY_BE,
            expect![[r#"
                header.stamp.sec = Int(1700000000)
                header.frame_id = Str("odom")
                child_frame_id = Str("base_link")
                pose.pose.position.x = Float(1.5)
                pose.pose.position.y = Float(-2.25)
                pose.pose.orientation.z = Float(0.38268343236508984)
                pose.covariance[0] = Float(0.0)
                pose.covariance[35] = Float(3.5)
                twist.twist.linear.x = Float(0.5)
                twist.twist.angular.z = Float(-0.75)
                twist.covariance[7] = Float(-0.07)
                pose.pose.position.x = Float(1.5)
            "#]],
        );
    }

    #[test]
    fn decodes_every_alignment_rule() {
        check_both(
            &mixed(),
            &[
                "flag",
                "small",
                "medium",
                "values[0]",
                "values[2]",
                "values[3]",
                "names[0]",
                "names[1]",
                "names[2]",
                "names[9]",
                "short_name",
                "points[1].y",
                "points[0].z",
                "points[2].x",
                "triple[1]",
                "bytes[4]",
                "bytes[5]",
                "big",
                "last",
            ],
            MIXED_LE,
            MIXED_BE,
            expect![[r#"
                flag = Bool(true)
                small = Int(-5)
                medium = UInt(65535)
                values[0] = Float(0.5)
                values[2] = Float(2.5)
                values[3] = none
                names[0] = Str("a")
                names[1] = Str("")
                names[2] = Str("robot")
                names[9] = none
                short_name = Str("abc")
                points[1].y = Float(5.0)
                points[0].z = Float(3.0)
                points[2].x = none
                triple[1] = Int(-8)
                bytes[4] = UInt(5)
                bytes[5] = none
                big = Int(-9007199254740993)
                last = Float(0.25)
            "#]],
        );
    }

    #[test]
    fn every_single_field_alone_agrees_with_all_at_once() {
        // Each path compiled alone takes other skips and stops than all
        // together; the values must not depend on that.
        let ty = mixed();
        let paths = [
            "flag",
            "medium",
            "values[1]",
            "names[2]",
            "short_name",
            "points[1].x",
            "triple[2]",
            "bytes[0]",
            "big",
            "last",
        ];
        let together = extractor(&ty, &paths).extract(MIXED_LE).expect("decodes");
        for (path, value) in paths.iter().zip(together) {
            let alone = extractor(&ty, &[path]).extract(MIXED_BE).expect("decodes");
            assert_eq!(alone, vec![value], "{path}");
        }
    }

    /// A message in XCDR2 (`00 07`): 8-byte values align to 4, and arrays
    /// and sequences of strings and messages start with a DHEADER.
    #[test]
    fn decodes_plain_xcdr2() {
        let ty = resolve(
            "pkg/msg/X",
            "uint8 a\nfloat64 b\nstring[] names\nP[] points\nP[2] pair\nuint16[] shorts\nint64 last\n\
             ===\nMSG: pkg/P\nint32 i\nfloat64 d\n",
        );
        let mut data = vec![0x00, 0x07, 0x00, 0x00];
        data.push(7); // a
        data.extend([0; 3]); // padding to 4, not 8
        data.extend(2.5f64.to_le_bytes()); // b
        // names: DHEADER (the bytes after it), count 2, "hi", "".
        data.extend(20u32.to_le_bytes());
        data.extend(2u32.to_le_bytes());
        data.extend(3u32.to_le_bytes());
        data.extend(b"hi\0\0"); // with padding
        data.extend(1u32.to_le_bytes());
        data.extend([0, 0, 0, 0]); // "\0" and padding
        // points: DHEADER, count 1, P { i, d }.
        data.extend(16u32.to_le_bytes());
        data.extend(1u32.to_le_bytes());
        data.extend((-3i32).to_le_bytes());
        data.extend(0.5f64.to_le_bytes());
        // pair: DHEADER, two P.
        data.extend(24u32.to_le_bytes());
        for (i, d) in [(10i32, 1.0f64), (20, 2.0)] {
            data.extend(i.to_le_bytes());
            data.extend(d.to_le_bytes());
        }
        // shorts: no DHEADER (primitive elements).
        data.extend(3u32.to_le_bytes());
        data.extend([1, 0, 2, 0, 3, 0]);
        data.extend([0, 0]); // padding to 4 for the int64
        data.extend((-1i64).to_le_bytes());
        check(
            &ty,
            &[
                "a",
                "b",
                "names[0]",
                "names[1]",
                "points[0].i",
                "points[0].d",
                "pair[1].i",
                "shorts[2]",
                "last",
            ],
            &data,
            expect![[r#"
                a = UInt(7)
                b = Float(2.5)
                names[0] = Str("hi")
                names[1] = Str("")
                points[0].i = Int(-3)
                points[0].d = Float(0.5)
                pair[1].i = Int(20)
                shorts[2] = UInt(3)
                last = Int(-1)
            "#]],
        );
        // Passing over the delimited fields by their DHEADERs lands on the
        // same last value.
        check(
            &ty,
            &["last"],
            &data,
            expect![[r#"
            last = Int(-1)
        "#]],
        );
    }

    #[test]
    fn decodes_wstrings_as_rmw_fastrtps_writes_them() {
        let ty = resolve("pkg/msg/W", "wstring text\nwstring[] more\nint8 after\n");
        let mut data = vec![0x00, 0x01, 0x00, 0x00];
        // "aé😀": a, é, and a surrogate pair, each unit a u32.
        let units: Vec<u16> = "aé😀".encode_utf16().collect();
        data.extend((units.len() as u32).to_le_bytes());
        for unit in &units {
            data.extend(u32::from(*unit).to_le_bytes());
        }
        data.extend(1u32.to_le_bytes()); // more: one
        data.extend(1u32.to_le_bytes());
        data.extend(u32::from(b'z').to_le_bytes());
        data.push(0x7f);
        check(
            &ty,
            &["text", "more[0]", "after"],
            &data,
            expect![[r#"
            text = Str("aé😀")
            more[0] = Str("z")
            after = Int(127)
        "#]],
        );
        check(
            &ty,
            &["after"],
            &data,
            expect![[r#"
            after = Int(127)
        "#]],
        );
    }

    #[test]
    fn a_message_without_fields_is_one_byte() {
        let ty = resolve(
            "pkg/msg/E",
            "Empty[] many\nEmpty one\nuint8 after\n===\nMSG: pkg/Empty\n",
        );
        let data = [0x00, 0x01, 0x00, 0x00, 2, 0, 0, 0, 0, 0, 0, 9];
        check(
            &ty,
            &["after"],
            &data,
            expect![[r#"
            after = UInt(9)
        "#]],
        );
    }

    #[test]
    fn a_zero_length_string_is_empty() {
        let ty = resolve("pkg/msg/S", "string a\nint32 b\n");
        let data = [0x00, 0x01, 0x00, 0x00, 0, 0, 0, 0, 5, 0, 0, 0];
        check(
            &ty,
            &["a", "b"],
            &data,
            expect![[r#"
            a = Str("")
            b = Int(5)
        "#]],
        );
    }

    #[test]
    fn empty_sequences_take_no_padding() {
        // An empty float64[] ends at offset 4; the int32 that follows is
        // there, not at 8.
        let ty = resolve("pkg/msg/S", "float64[] none\nint32 b\nfloat64 c\n");
        let mut data = vec![0x00, 0x01, 0x00, 0x00, 0, 0, 0, 0];
        data.extend(6i32.to_le_bytes());
        data.extend(1.25f64.to_le_bytes());
        check(
            &ty,
            &["b", "c"],
            &data,
            expect![[r#"
            b = Int(6)
            c = Float(1.25)
        "#]],
        );
    }

    #[test]
    fn bad_headers() {
        let ty = resolve("pkg/msg/S", "int32 b\n");
        let cases = [
            (
                &[][..],
                expect!["error at 0: message of 0 bytes is shorter than the 4-byte CDR header"],
            ),
            (
                &[0, 1, 0][..],
                expect!["error at 0: message of 3 bytes is shorter than the 4-byte CDR header"],
            ),
            (
                &[0, 3, 0, 0][..],
                expect![[
                    r#"error at 0: encapsulation header 00 03 is not supported (parameter-list CDR); expected 00 01 or 00 00 (CDR), or 00 07 or 00 06 (XCDR2)"#
                ]],
            ),
            (
                &[0, 9, 0, 0][..],
                expect![[
                    r#"error at 0: encapsulation header 00 09 is not supported (delimited XCDR2, for appendable types); expected 00 01 or 00 00 (CDR), or 00 07 or 00 06 (XCDR2)"#
                ]],
            ),
            (
                &[0, 0x0b, 0, 0][..],
                expect![[
                    r#"error at 0: encapsulation header 00 0b is not supported (parameter-list XCDR2, for mutable types); expected 00 01 or 00 00 (CDR), or 00 07 or 00 06 (XCDR2)"#
                ]],
            ),
            (
                &[1, 1, 0, 0][..],
                expect![[
                    r#"error at 0: encapsulation header 01 01 is not supported (not a known encapsulation); expected 00 01 or 00 00 (CDR), or 00 07 or 00 06 (XCDR2)"#
                ]],
            ),
        ];
        for (data, expect) in cases {
            check(&ty, &["b"], data, expect);
        }
    }

    #[test]
    fn truncated_messages_name_the_field() {
        let odometry = odometry();
        check(
            &odometry,
            &["twist.covariance[35]"],
            &ODOMETRY_LE[..100],
            expect![
                "error at 100: message ends at byte 100 inside field `pose.covariance`: 288 bytes needed from byte 100"
            ],
        );
        check(
            &odometry,
            &["pose.pose.position.x"],
            &ODOMETRY_LE[..40],
            expect![
                "error at 44: message ends at byte 40 inside field `pose.pose.position.x`: 8 bytes needed from byte 44"
            ],
        );
        check(
            &odometry,
            &["child_frame_id"],
            &ODOMETRY_LE[..14],
            expect![[
                r#"error at 12: message ends at byte 14 inside field `header.frame_id`: 4 bytes needed from byte 12"#
            ]],
        );
        check(
            &odometry,
            &["twist.twist.linear.x"],
            &ODOMETRY_LE[..30],
            expect![
                "error at 28: message ends at byte 30 inside field `child_frame_id`: 10 bytes needed from byte 28"
            ],
        );
        // Every prefix of every fixture fails cleanly or decodes.
        for length in 0..ODOMETRY_LE.len() {
            let result = extractor(&odometry, &["twist.covariance[35]", "header.frame_id"])
                .extract(&ODOMETRY_LE[..length]);
            assert!(result.is_err(), "{length}");
        }
        let mixed = mixed();
        let all = extractor(&mixed, &["last", "names[2]", "points[1].z"]);
        for length in 0..MIXED_LE.len() {
            assert!(all.extract(&MIXED_LE[..length]).is_err(), "{length}");
            assert!(all.extract(&MIXED_BE[..length]).is_err(), "{length}");
        }
    }

    #[test]
    fn huge_declared_lengths_are_errors_not_allocations() {
        let ty = resolve(
            "pkg/msg/H",
            "string text\nfloat64[] values\nP[] points\nwstring wide\nint8 after\n===\nMSG: pkg/P\nstring name\n",
        );
        let header = [0x00, 0x01, 0x00, 0x00];
        let with = |rest: &[u8]| [&header[..], rest].concat();
        check(
            &ty,
            &["text"],
            &with(&[0xff, 0xff, 0xff, 0xff, b'a']),
            expect![[
                r#"error at 8: message ends at byte 9 inside field `text`: 4294967295 bytes needed from byte 8"#
            ]],
        );
        check(
            &ty,
            &["values[0]"],
            &with(&[1, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 0xff, 0x7f]),
            expect![[
                r#"error at 16: field `values` declares 2147483647 elements at byte 16, more than the 0 bytes left can hold"#
            ]],
        );
        check(
            &ty,
            &["after"],
            &with(&[1, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 0xff, 0xff, 1, 2, 3]),
            expect![[
                r#"error at 16: field `values` declares 4294967295 elements at byte 16, more than the 3 bytes left can hold"#
            ]],
        );
        check(
            &ty,
            &["points[3].name"],
            &with(&[
                1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x00, 0x00, 0x00, 0x10, 0, 0, 0, 0,
            ]),
            expect![[
                r#"error at 20: field `points` declares 268435456 elements at byte 20, more than the 4 bytes left can hold"#
            ]],
        );
        check(
            &ty,
            &["after"],
            &with(&[
                1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 0xff, 0xff,
            ]),
            expect![[
                r#"error at 24: message ends at byte 24 inside field `wide`: 17179869180 bytes needed from byte 24"#
            ]],
        );
    }

    #[test]
    fn bools_other_than_0_and_1_are_errors() {
        let ty = resolve("pkg/msg/B", "bool a\n");
        check(
            &ty,
            &["a"],
            &[0, 1, 0, 0, 2],
            expect!["error at 4: field `a` at byte 4 is a bool of 2, not 0 or 1"],
        );
    }

    #[test]
    fn paths_must_end_at_one_value() {
        let odometry = odometry();
        let cases = [
            (
                "pose",
                expect![[
                    r#"step 0: `pose` is a geometry_msgs/msg/PoseWithCovariance, not one value; pick one of its fields: `pose`, `covariance`"#
                ]],
            ),
            (
                "pose.covariance",
                expect!["step 1: `covariance` is an array; pick one element (`covariance[0]`)"],
            ),
            (
                "pose.posiiton",
                expect![[
                    r#"step 1: `posiiton` is not a field of geometry_msgs/msg/PoseWithCovariance; it has `pose`, `covariance`"#
                ]],
            ),
        ];
        for (path, expect) in cases {
            let steps = parse_field_path(path).expect("parses");
            let error = Extractor::new(&odometry, &[steps]).expect_err(path);
            expect.assert_eq(&format!("step {}: {}", error.step, error.message));
        }
        let error = Extractor::new(&odometry, &[Vec::new()]).expect_err("empty");
        assert_eq!(
            error.message,
            "an empty path names the whole message, not one value"
        );
    }

    #[test]
    fn a_type_built_deeper_than_the_cap_is_refused() {
        let mut ty = Arc::new(MessageType {
            name: "pkg/msg/Leaf".to_owned(),
            fields: vec![super::super::definition::Field {
                name: "x".to_owned(),
                ty: FieldType::Float64,
                arity: Arity::Single,
            }],
        });
        for _ in 0..200 {
            ty = Arc::new(MessageType {
                name: "pkg/msg/Deep".to_owned(),
                fields: vec![super::super::definition::Field {
                    name: "next".to_owned(),
                    ty: FieldType::Message(ty),
                    arity: Arity::Single,
                }],
            });
        }
        let error = Extractor::new(&ty, &[]).expect_err("too deep");
        assert_eq!(
            error.message,
            "pkg/msg/Deep nests types deeper than 64 levels"
        );
    }

    proptest::proptest! {
        #[test]
        fn any_bytes_decode_or_fail_cleanly(
            header in proptest::sample::select(vec![[0u8, 1], [0, 0], [0, 7], [0, 6]]),
            body in proptest::collection::vec(proptest::num::u8::ANY, 0..400),
        ) {
            let data = [&header[..], &[0, 0], &body[..]].concat();
            let odometry = odometry();
            let mixed = mixed();
            for (ty, paths) in [
                (&odometry, &["header.frame_id", "pose.covariance[35]", "twist.twist.angular.z"][..]),
                (&mixed, &["names[1]", "points[3].z", "last"][..]),
                (&mixed, &["bytes[2]"][..]),
            ] {
                let _ = extractor(ty, paths).extract(&data);
            }
        }

        #[test]
        fn corrupted_fixtures_decode_or_fail_cleanly(
            at in 0usize..168,
            byte in proptest::num::u8::ANY,
        ) {
            let mut data = MIXED_LE.to_vec();
            data[at] = byte;
            let _ = extractor(&mixed(), &["names[2]", "points[1].x", "bytes[4]", "last"]).extract(&data);
            let mut data = ODOMETRY_BE.to_vec();
            data[at * 4] = byte;
            let _ = extractor(&odometry(), &["child_frame_id", "twist.covariance[35]"]).extract(&data);
        }
    }

    #[test]
    fn repeat_matches_stepping() {
        let sizes = [13, 7, 20, 3, 9, 1, 16, 5];
        for start in 0..8u64 {
            for count in 0..40 {
                let mut position = start;
                for _ in 0..count {
                    position += sizes[(position % 8) as usize];
                }
                assert_eq!(
                    repeat(&sizes, start, count),
                    position - start,
                    "{start} {count}"
                );
            }
        }
    }

    #[test]
    fn as_f64() {
        assert_eq!(Scalar::Bool(true).as_f64(), Some(1.0));
        assert_eq!(Scalar::Int(-3).as_f64(), Some(-3.0));
        assert_eq!(Scalar::UInt(7).as_f64(), Some(7.0));
        assert_eq!(Scalar::Float(0.5).as_f64(), Some(0.5));
        assert_eq!(Scalar::Str("1".to_owned()).as_f64(), None);
    }
}
