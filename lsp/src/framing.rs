//! The guard in front of the protocol: reads the client's byte stream,
//! frame by frame, and passes on only the frames the transport can decode.
//!
//! `tower-lsp-server` ends the whole session on the first frame it cannot
//! decode (its framed reader stops after an error), and it buffers a frame
//! of any declared length. So every frame is checked here first: its
//! headers, a `Content-Length` of at most [`MAX_FRAME`] bytes, and a body
//! that is a JSON-RPC 2.0 request, notification or response. A malformed
//! frame is logged to stderr (where editors keep the server's log) and
//! skipped; an oversized one is refused and its body skipped without being
//! held. The session goes on either way.
//!
//! After a bad frame the guard finds the next one by its header: it looks
//! for the next `Content-Length: N` line, starting right after the bad
//! frame's headers, so a body that a wrong length cut short or ran past is
//! looked through again rather than read as headers. While reading any
//! body it also watches for such a line: JSON cannot hold one (a raw line
//! break never appears inside a JSON string), so one seen inside a declared
//! body means that the length was a lie, and the next frame starts there.
//! A client that declares more than it sends is therefore not waited on to
//! the end of its stream.

use std::io::Write as _;

use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tower_lsp_server::jsonrpc::{Request, Response};

/// The largest frame passed on: 64 MiB, four times the largest machine a
/// `didOpen` may carry with room for JSON escapes.
pub const MAX_FRAME: u64 = 64 << 20;

/// The longest header line read: anything longer is not a header.
const MAX_HEADER_LINE: usize = 8 << 10;

/// How much is read from the client at a time.
const CHUNK: usize = 64 << 10;

/// What one frame turned out to be.
#[derive(Debug, PartialEq, Eq)]
enum Frame {
    /// A body the transport can decode; whether it is the `exit`
    /// notification, after which nothing more is read.
    Message(Vec<u8>, bool),
    /// Skipped, with the reason for the log.
    Skipped(String),
    /// The input ended.
    End,
}

/// Copies the well-formed frames of `input` to `output` until `input` ends,
/// `output` closes or `exit` has been passed on, logging each skipped frame
/// with `log`.
pub async fn forward(
    input: impl AsyncRead + Unpin,
    mut output: impl AsyncWrite + Unpin,
    mut log: impl FnMut(&str),
) {
    let mut input = Input::new(input);
    let mut number = 0u64;
    loop {
        number += 1;
        match input.next_frame().await {
            Frame::Message(body, exit) => {
                let header = format!("Content-Length: {}\r\n\r\n", body.len());
                let written = async {
                    output.write_all(header.as_bytes()).await?;
                    output.write_all(&body).await?;
                    output.flush().await
                };
                if written.await.is_err() || exit {
                    return;
                }
            }
            Frame::Skipped(reason) => log(&format!("srtr lsp: skipped message {number}: {reason}")),
            Frame::End => return,
        }
    }
}

/// `forward` with the log on stderr.
pub async fn forward_logging_to_stderr(
    input: impl AsyncRead + Unpin,
    output: impl AsyncWrite + Unpin,
) {
    forward(input, output, |line| {
        let _ = writeln!(std::io::stderr().lock(), "{line}");
    })
    .await;
}

/// The client's bytes, buffered so that a body can be looked at before it
/// is taken, and looked through again when it turns out not to be one.
struct Input<R> {
    reader: R,
    /// What has been read and not consumed is `buffer[start..]`.
    buffer: Vec<u8>,
    start: usize,
    /// The reader ended (or failed, which ends the session the same way).
    ended: bool,
}

/// One header line, as [`Input::line`] reads it.
enum Line {
    /// The line without its line break.
    Text(Vec<u8>),
    /// Longer than [`MAX_HEADER_LINE`]: skipped to its end, not held.
    TooLong,
    /// The input ended; whether anything of a line came before.
    End(bool),
}

/// What reading a body of a declared length found.
enum Body {
    /// All of it is in the buffer, with no frame header inside.
    Whole,
    /// Another frame's header starts this many bytes in: the length lied.
    Interrupted(usize),
    /// The input ended this many bytes in.
    Ended(usize),
}

impl<R: AsyncRead + Unpin> Input<R> {
    fn new(reader: R) -> Self {
        Input {
            reader,
            buffer: Vec::new(),
            start: 0,
            ended: false,
        }
    }

    fn available(&self) -> &[u8] {
        &self.buffer[self.start..]
    }

    fn consume(&mut self, n: usize) {
        self.start = (self.start + n).min(self.buffer.len());
    }

    /// Reads more of the input; `false` once it has ended.
    async fn fill(&mut self) -> bool {
        if self.ended {
            return false;
        }
        if self.start > 0 && self.start >= self.buffer.len() / 2 {
            self.buffer.drain(..self.start);
            self.start = 0;
        }
        self.buffer.reserve(CHUNK);
        match self.reader.read_buf(&mut self.buffer).await {
            Ok(0) | Err(_) => {
                self.ended = true;
                false
            }
            Ok(_) => true,
        }
    }

    /// Reads one frame: headers up to the blank line, then the body. After
    /// a bad frame the input is left where the next one starts.
    async fn next_frame(&mut self) -> Frame {
        let mut length: Option<Result<u64, String>> = None;
        let mut problem: Option<String> = None;
        let mut lines = 0;
        loop {
            let line = match self.line().await {
                Line::Text(line) => line,
                Line::TooLong => {
                    lines += 1;
                    problem.get_or_insert_with(|| {
                        format!("a header line longer than {MAX_HEADER_LINE} bytes")
                    });
                    continue;
                }
                Line::End(partial) => {
                    return match (lines, partial, problem) {
                        (0, false, _) => Frame::End,
                        // Whatever came before the end is reported, then the end.
                        (_, _, Some(problem)) => {
                            Frame::Skipped(format!("{problem}, then the input ended"))
                        }
                        _ => Frame::Skipped("the input ended inside the headers".to_owned()),
                    };
                }
            };
            lines += 1;
            let text = String::from_utf8_lossy(&line);
            let text = text.trim_end_matches('\r');
            if text.is_empty() {
                if lines == 1 {
                    // Blank lines between frames are no frame at all.
                    lines = 0;
                    continue;
                }
                break;
            }
            match text.split_once(':') {
                Some((name, value)) if name.eq_ignore_ascii_case("content-length") => {
                    length = Some(parse_length(value.trim()));
                }
                Some((name, value)) if name.eq_ignore_ascii_case("content-type") => {
                    let charset = value
                        .split(';')
                        .skip(1)
                        .map(str::trim)
                        .find_map(|p| p.strip_prefix("charset="));
                    if !matches!(charset, None | Some("utf-8" | "utf8")) {
                        problem.get_or_insert_with(|| {
                            format!(
                                "unsupported `Content-Type` `{}`: expected UTF-8",
                                value.trim()
                            )
                        });
                    }
                }
                Some(_) => {}
                None => {
                    problem.get_or_insert_with(|| {
                        format!("`{}` is not a header (`Name: value`)", shorten(text))
                    });
                }
            }
        }
        let length = match length {
            Some(Ok(length)) => length,
            Some(Err(why)) => {
                // What follows is a body of unknown length: the next frame
                // is found by its header.
                self.resync().await;
                return Frame::Skipped(problem.unwrap_or(why));
            }
            None => {
                self.resync().await;
                return Frame::Skipped(
                    problem.unwrap_or_else(|| "no `Content-Length` header".to_owned()),
                );
            }
        };
        if length > MAX_FRAME {
            return self.skip_oversized(length).await;
        }
        // At most MAX_FRAME, so it fits.
        let length = length as usize;
        match self.body(length).await {
            Body::Whole => {}
            Body::Interrupted(at) => {
                self.consume(at);
                return Frame::Skipped(format!(
                    "a `Content-Length` of {length} runs into the next frame, {at} bytes in"
                ));
            }
            Body::Ended(read) => {
                self.consume(read);
                return Frame::Skipped(format!(
                    "the input ended {read} bytes into a body of {length}"
                ));
            }
        }
        let checked = match problem {
            Some(problem) => Err(problem),
            None => check_body(&self.available()[..length]),
        };
        match checked {
            Ok(exit) => {
                let body = self.available()[..length].to_vec();
                self.consume(length);
                Frame::Message(body, exit)
            }
            Err(reason) => {
                // A length that cut the body short leaves the rest of it
                // in the input: the next frame is looked for from here.
                self.resync().await;
                Frame::Skipped(reason)
            }
        }
    }

    /// The next header line, up to [`MAX_HEADER_LINE`] bytes.
    async fn line(&mut self) -> Line {
        let mut looked = 0;
        loop {
            let available = self.available();
            let window = &available[..available.len().min(MAX_HEADER_LINE + 1)];
            if let Some(at) = window[looked..].iter().position(|&b| b == b'\n') {
                let line = window[..looked + at].to_vec();
                self.consume(looked + at + 1);
                return Line::Text(line);
            }
            looked = window.len();
            if looked > MAX_HEADER_LINE {
                // Not a header: skipped to the end of this line, not held.
                loop {
                    let available = self.available();
                    if let Some(at) = available.iter().position(|&b| b == b'\n') {
                        self.consume(at + 1);
                        return Line::TooLong;
                    }
                    let n = available.len();
                    self.consume(n);
                    if !self.fill().await {
                        return Line::TooLong;
                    }
                }
            }
            if !self.fill().await {
                let partial = !self.available().is_empty();
                let n = self.available().len();
                self.consume(n);
                return Line::End(partial);
            }
        }
    }

    /// Waits until `length` bytes are buffered, or a frame header shows
    /// inside them, or the input ends.
    async fn body(&mut self, length: usize) -> Body {
        let mut scanned = 0;
        loop {
            let available = self.available();
            let window = &available[..available.len().min(length)];
            match scan(&window[scanned..]) {
                Scan::Found(at) => return Body::Interrupted(scanned + at),
                // Decided once more is read, or at the end of the body.
                Scan::Partial(at) => scanned += at,
                Scan::None => scanned = window.len(),
            }
            if window.len() == length {
                return Body::Whole;
            }
            if !self.fill().await {
                return Body::Ended(self.available().len());
            }
        }
    }

    /// Skips a body of `length` bytes, over [`MAX_FRAME`], without holding
    /// it: to its end, or to a frame header inside it.
    async fn skip_oversized(&mut self, length: u64) -> Frame {
        let limit = MAX_FRAME >> 20;
        let mut skipped = 0u64;
        loop {
            let available = self.available();
            let left = usize::try_from(length - skipped).unwrap_or(usize::MAX);
            let window = &available[..available.len().min(left)];
            let body_ends_here = window.len() == left;
            let keep = match scan(window) {
                Scan::Found(at) => {
                    self.consume(at);
                    return Frame::Skipped(format!(
                        "a body of {length} bytes, over the {limit} MiB limit, and the next frame {} bytes in",
                        skipped + at as u64
                    ));
                }
                Scan::Partial(at) => at,
                Scan::None => window.len(),
            };
            self.consume(keep);
            skipped += keep as u64;
            if skipped == length || body_ends_here {
                // The end of the body. A header it cuts off is left to be
                // read as the next frame's.
                return Frame::Skipped(format!(
                    "a body of {length} bytes, over the {limit} MiB limit"
                ));
            }
            if !self.fill().await {
                let n = self.available().len();
                self.consume(n);
                return Frame::Skipped(format!(
                    "a body of {length} bytes, over the {limit} MiB limit (the input ended inside it)"
                ));
            }
        }
    }

    /// Skips to the next frame header (or the end of the input).
    async fn resync(&mut self) {
        loop {
            match scan(self.available()) {
                Scan::Found(at) => {
                    self.consume(at);
                    return;
                }
                Scan::Partial(at) => self.consume(at),
                Scan::None => {
                    let n = self.available().len();
                    self.consume(n);
                }
            }
            if !self.fill().await {
                return;
            }
        }
    }
}

/// A `Content-Length` value as a length, or why it is none.
fn parse_length(value: &str) -> Result<u64, String> {
    match value.parse::<u64>() {
        Ok(n) => Ok(n),
        Err(_) if !value.is_empty() && value.bytes().all(|b| b.is_ascii_digit()) => Err(format!(
            "`Content-Length` is too large to be a length: `{}`",
            shorten(value)
        )),
        Err(_) => Err(format!(
            "`Content-Length` is not a number: `{}`",
            shorten(value)
        )),
    }
}

/// Where a frame header shows in some bytes.
#[derive(Debug, PartialEq, Eq)]
enum Scan {
    /// A whole `Content-Length: N` line starts here.
    Found(usize),
    /// One may start here: the bytes end before it is decided.
    Partial(usize),
    None,
}

/// The first `Content-Length: N` line in `bytes` (the name in any case,
/// then digits and a line break), or the start of what may become one.
fn scan(bytes: &[u8]) -> Scan {
    const NAME: &[u8] = b"content-length:";
    // No length has this many digits: a longer run is no header.
    const MAX_DIGITS: usize = 24;
    let mut from = 0;
    while let Some(at) = bytes[from..]
        .iter()
        .position(|&b| b.eq_ignore_ascii_case(&b'c'))
    {
        let start = from + at;
        from = start + 1;
        let rest = &bytes[start..];
        let name = rest.len().min(NAME.len());
        if !rest[..name].eq_ignore_ascii_case(&NAME[..name]) {
            continue;
        }
        if name < NAME.len() {
            return Scan::Partial(start);
        }
        let blanks = |mut i: usize| {
            while rest.get(i).is_some_and(|&b| b == b' ' || b == b'\t') {
                i += 1;
            }
            i
        };
        let digits = blanks(NAME.len());
        let mut i = digits;
        while rest.get(i).is_some_and(u8::is_ascii_digit) && i - digits <= MAX_DIGITS {
            i += 1;
        }
        let count = i - digits;
        let i = blanks(i);
        match (rest.get(i), rest.get(i + 1)) {
            _ if count > MAX_DIGITS => {}
            (None, _) | (Some(b'\r'), None) => return Scan::Partial(start),
            (Some(b'\n'), _) | (Some(b'\r'), Some(b'\n')) if count > 0 => {
                return Scan::Found(start);
            }
            _ => {}
        }
    }
    Scan::None
}

/// A body passes when the transport decodes it: a JSON-RPC 2.0 response,
/// or a request or notification, exactly as `tower-lsp-server` reads them
/// (UTF-8, then straight from the text, so that a duplicate key fails here
/// as it fails there; through a `Value` the last one would silently win).
/// `Ok(true)` for the `exit` notification.
fn check_body(body: &[u8]) -> Result<bool, String> {
    if body.is_empty() {
        return Err("an empty body".to_owned());
    }
    let Ok(text) = std::str::from_utf8(body) else {
        return Err("the body is not UTF-8".to_owned());
    };
    // Requests and notifications are most frames: one parse for them. The
    // transport takes a body that is both a response and a request for a
    // response, which matters only for telling `exit`.
    if let Ok(request) = serde_json::from_str::<Request>(text) {
        let exit = request.method() == "exit" && request.id().is_none();
        return Ok(exit && serde_json::from_str::<Response>(text).is_err());
    }
    if serde_json::from_str::<Response>(text).is_ok() {
        return Ok(false);
    }
    match serde_json::from_str::<serde::de::IgnoredAny>(text) {
        Err(error) => Err(format!("the body is not JSON: {error}")),
        Ok(_) => Err("the body is not a JSON-RPC 2.0 request, notification or response".to_owned()),
    }
}

fn shorten(text: &str) -> String {
    const SHOWN: usize = 60;
    match text.char_indices().nth(SHOWN) {
        Some((at, _)) => format!("{}…", &text[..at]),
        None => text.to_owned(),
    }
    .chars()
    .map(|c| if c.is_control() { '�' } else { c })
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What `forward` passes on and logs for `input`.
    fn run(input: &[u8]) -> (Vec<u8>, Vec<String>) {
        run_from(input)
    }

    fn run_from(input: impl AsyncRead + Unpin) -> (Vec<u8>, Vec<String>) {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .build()
            .expect("a runtime");
        let mut out = Vec::new();
        let mut logged = Vec::new();
        runtime.block_on(forward(input, &mut out, |line| {
            logged.push(line.to_owned())
        }));
        (out, logged)
    }

    /// A reader that hands over one byte at a time, so that every header
    /// and body is split across reads somewhere.
    struct Trickle<'a>(&'a [u8]);

    impl AsyncRead for Trickle<'_> {
        fn poll_read(
            mut self: std::pin::Pin<&mut Self>,
            _: &mut std::task::Context<'_>,
            buf: &mut tokio::io::ReadBuf<'_>,
        ) -> std::task::Poll<std::io::Result<()>> {
            if let Some((first, rest)) = self.0.split_first() {
                buf.put_slice(&[*first]);
                self.0 = rest;
            }
            std::task::Poll::Ready(Ok(()))
        }
    }

    fn frame(body: &str) -> Vec<u8> {
        format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
    }

    const PING: &str = r#"{"jsonrpc":"2.0","id":1,"method":"shutdown"}"#;

    /// What the body check said when it parsed every body three times:
    /// JSON first, then a response, then a request.
    fn three_parses(body: &str) -> Result<bool, ()> {
        serde_json::from_str::<serde::de::IgnoredAny>(body).map_err(|_| ())?;
        if serde_json::from_str::<Response>(body).is_ok() {
            Ok(false)
        } else if let Ok(request) = serde_json::from_str::<Request>(body) {
            Ok(request.method() == "exit" && request.id().is_none())
        } else {
            Err(())
        }
    }

    #[test]
    fn one_parse_tells_bodies_apart_as_three_did() {
        for body in [
            r#"{"jsonrpc":"2.0","method":"exit"}"#,
            r#"{"jsonrpc":"2.0","method":"exit","id":1}"#,
            r#"{"jsonrpc":"2.0","method":"exit","id":null}"#,
            r#"{"jsonrpc":"2.0","method":"exit","result":null,"id":null}"#,
            r#"{"jsonrpc":"2.0","method":"exit","result":1,"id":1}"#,
            r#"{"jsonrpc":"2.0","method":"exit","error":{"code":1,"message":"x"},"id":2}"#,
            r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#,
            r#"{"jsonrpc":"2.0","result":{},"id":3}"#,
            r#"{"jsonrpc":"2.0","method":"exit","method":"exit"}"#,
            r#"{"jsonrpc":"1.0","method":"exit"}"#,
            r#"{"method":"exit"}"#,
            r#"[1,2]"#,
            r#"{"jsonrpc":"2.0","method":"exit""#,
            "42",
        ] {
            assert_eq!(
                check_body(body.as_bytes()).map_err(|_| ()),
                three_parses(body),
                "{body}"
            );
        }
        assert!(
            check_body(b"{")
                .expect_err("not JSON")
                .starts_with("the body is not JSON"),
        );
        assert!(
            check_body(b"[1]")
                .expect_err("not JSON-RPC")
                .starts_with("the body is not a JSON-RPC 2.0"),
        );
    }

    #[test]
    fn well_formed_frames_pass_unchanged() {
        let mut input = frame(PING);
        input.extend(b"Content-Type: application/vscode-jsonrpc; charset=utf-8\r\n");
        input.extend(frame(r#"{"jsonrpc":"2.0","method":"exit"}"#));
        let (out, logged) = run(&input);
        let mut expected = frame(PING);
        expected.extend(frame(r#"{"jsonrpc":"2.0","method":"exit"}"#));
        assert_eq!(
            String::from_utf8_lossy(&out),
            String::from_utf8_lossy(&expected)
        );
        assert!(logged.is_empty(), "{logged:?}");
    }

    #[test]
    fn malformed_frames_are_logged_and_skipped_and_the_next_one_passes() {
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (
                frame("{not json"),
                "skipped message 1: the body is not JSON",
            ),
            (frame(r#"{"hello":"world"}"#), "not a JSON-RPC 2.0 request"),
            (frame(r#"[1,2,3]"#), "not a JSON-RPC 2.0 request"),
            // Found by the `server` fuzz target: through a `Value` the last
            // `id` won and the frame passed, and then the transport, which
            // reads the text itself, ended the session on it.
            (
                frame(r#"{"jsonrpc":"2.0","id":34,"id":43,"method":"shutdown"}"#),
                "not a JSON-RPC 2.0 request",
            ),
            (
                b"Content-Length: 3\r\n\r\n\"\xff\"".to_vec(),
                "the body is not UTF-8",
            ),
            (frame(""), "an empty body"),
            (
                b"Content-Length: abc\r\n\r\n".to_vec(),
                "`Content-Length` is not a number: `abc`",
            ),
            (
                b"garbage line\r\n\r\n".to_vec(),
                "`garbage line` is not a header",
            ),
            (b"X-Other: 1\r\n\r\n".to_vec(), "no `Content-Length` header"),
            (
                format!(
                    "Content-Type: text/plain; charset=latin1\r\n{}",
                    String::from_utf8_lossy(&frame(PING))
                )
                .into_bytes(),
                "unsupported `Content-Type`",
            ),
        ];
        for (bad, reason) in cases {
            let mut input = bad.clone();
            input.extend(frame(PING));
            let (out, logged) = run(&input);
            assert_eq!(
                out,
                frame(PING),
                "after {:?}",
                String::from_utf8_lossy(&bad)
            );
            assert_eq!(logged.len(), 1, "{logged:?}");
            assert!(logged[0].contains(reason), "{logged:?} for {reason}");
        }
    }

    /// Found by a hostile run: after each of these the rest of the body
    /// was read as headers, and every later frame was skipped.
    #[test]
    fn after_a_bad_length_the_next_frame_is_found_by_its_header() {
        let body = r#"{"jsonrpc":"2.0","id":2,"method":"textDocument/hover","params":{"text":"état über"}}"#;
        let characters = body.chars().count();
        let bytes = body.len();
        let cases: Vec<(String, String)> = vec![
            (
                format!("X-Other: 1\r\n\r\n{body}"),
                "no `Content-Length` header".to_owned(),
            ),
            (
                format!("Content-Length: abc\r\n\r\n{body}"),
                "`Content-Length` is not a number: `abc`".to_owned(),
            ),
            (
                format!("Content-Length: 18446744073709551616\r\n\r\n{body}"),
                "too large to be a length: `18446744073709551616`".to_owned(),
            ),
            // Over the limit, and a lie: skipped to the next header only.
            (
                format!("Content-Length: 100000000\r\n\r\n{body}"),
                format!("over the 64 MiB limit, and the next frame {bytes} bytes in"),
            ),
            // A client that counts characters, not bytes: too short.
            (
                format!("Content-Length: {characters}\r\n\r\n{body}"),
                "the body is not JSON".to_owned(),
            ),
            // Too long, into the next frame.
            (
                format!("Content-Length: {}\r\n\r\n{body}", body.len() + 30),
                format!("runs into the next frame, {bytes} bytes in"),
            ),
            // Too long, past everything that follows.
            (
                format!("Content-Length: 100000\r\n\r\n{body}"),
                format!("runs into the next frame, {bytes} bytes in"),
            ),
        ];
        for (bad, reason) in cases {
            let mut input = bad.clone().into_bytes();
            input.extend(frame(PING));
            input.extend(frame(PING));
            for (out, logged) in [run(&input), run_from(Trickle(&input))] {
                let mut expected = frame(PING);
                expected.extend(frame(PING));
                assert_eq!(
                    String::from_utf8_lossy(&out),
                    String::from_utf8_lossy(&expected),
                    "after {bad:?}: {logged:?}"
                );
                assert_eq!(logged.len(), 1, "{logged:?}");
                assert!(logged[0].contains(&reason), "{logged:?} for {reason}");
            }
        }
    }

    #[test]
    fn a_header_is_found_in_any_case_and_nowhere_inside_json() {
        assert_eq!(scan(b"xxCONTENT-length:12\r\n"), Scan::Found(2));
        assert_eq!(scan(b"}Content-Length: 7\n"), Scan::Found(1));
        assert_eq!(scan(b"}Content-Len"), Scan::Partial(1));
        assert_eq!(scan(b"}Content-Length: 12"), Scan::Partial(1));
        assert_eq!(scan(b"}Content-Length: 12\r"), Scan::Partial(1));
        // Inside a JSON string a line break is escaped.
        assert_eq!(scan(br#"{"a":"Content-Length: 12\r\n"}"#), Scan::None);
        assert_eq!(scan(br#"{"a":"Content-Length: 12"}"#), Scan::None);
        assert_eq!(scan(b"Content-Length: \r\n"), Scan::None);
    }

    #[test]
    fn an_oversized_frame_is_refused_without_being_held() {
        let mut input = format!("Content-Length: {}\r\n\r\n", MAX_FRAME + 1).into_bytes();
        input.resize(input.len() + (MAX_FRAME + 1) as usize, b' ');
        input.extend(frame(PING));
        let (out, logged) = run(&input);
        assert_eq!(out, frame(PING));
        assert_eq!(logged.len(), 1);
        assert!(logged[0].contains("over the 64 MiB limit"), "{logged:?}");

        // A length of 10^12 with little behind it: refused, and the end.
        let (out, logged) = run(b"Content-Length: 1000000000000\r\n\r\n{}");
        assert!(out.is_empty());
        assert_eq!(logged.len(), 1);
        assert!(logged[0].contains("over the 64 MiB limit (the input ended inside it)"));
    }

    #[test]
    fn a_header_line_without_end_is_not_read_whole() {
        let mut input = vec![b'x'; MAX_HEADER_LINE * 4];
        input.extend(b"\r\n\r\n");
        input.extend(frame(PING));
        let (out, logged) = run(&input);
        assert_eq!(out, frame(PING));
        assert!(logged[0].contains("longer than 8192 bytes"), "{logged:?}");
    }

    #[test]
    fn an_input_that_ends_mid_frame_is_reported() {
        let (out, logged) = run(b"Content-Length: 50\r\n\r\n{\"jsonrpc\"");
        assert!(out.is_empty());
        assert_eq!(logged.len(), 1);
        assert!(
            logged[0].contains("the input ended 10 bytes into a body of 50"),
            "{logged:?}"
        );
    }
}
