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

use std::io::Write as _;

use tokio::io::{AsyncBufRead, AsyncBufReadExt, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tower_lsp_server::jsonrpc::{Request, Response};

/// The largest frame passed on: 64 MiB, four times the largest machine a
/// `didOpen` may carry with room for JSON escapes.
pub const MAX_FRAME: u64 = 64 << 20;

/// The longest header line read: anything longer is not a header.
const MAX_HEADER_LINE: u64 = 8 << 10;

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
    mut input: impl AsyncBufRead + Unpin,
    mut output: impl AsyncWrite + Unpin,
    mut log: impl FnMut(&str),
) {
    let mut number = 0u64;
    loop {
        number += 1;
        match next_frame(&mut input).await {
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
    input: impl AsyncBufRead + Unpin,
    output: impl AsyncWrite + Unpin,
) {
    forward(input, output, |line| {
        let _ = writeln!(std::io::stderr().lock(), "{line}");
    })
    .await;
}

/// Reads one frame: headers up to the blank line, then the body.
async fn next_frame(input: &mut (impl AsyncBufRead + Unpin)) -> Frame {
    let mut length: Option<u64> = None;
    let mut problem: Option<String> = None;
    let mut lines = 0;
    loop {
        let mut line = Vec::new();
        let read = match (&mut *input)
            .take(MAX_HEADER_LINE + 1)
            .read_until(b'\n', &mut line)
            .await
        {
            Ok(read) => read,
            Err(_) => return Frame::End,
        };
        if read == 0 {
            return match (lines, problem) {
                (0, _) => Frame::End,
                // Whatever came before the end is reported, then the end.
                (_, Some(problem)) => Frame::Skipped(format!("{problem}, then the input ended")),
                (_, None) => Frame::Skipped("the input ended inside the headers".to_owned()),
            };
        }
        lines += 1;
        if read as u64 > MAX_HEADER_LINE {
            // Not a header: skip to the end of this line, then look on.
            if skip_line(input).await.is_err() {
                return Frame::End;
            }
            problem.get_or_insert_with(|| {
                format!("a header line longer than {MAX_HEADER_LINE} bytes")
            });
            continue;
        }
        let text = String::from_utf8_lossy(&line);
        let text = text.trim_end_matches(['\r', '\n']);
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
                match value.trim().parse::<u64>() {
                    Ok(n) => length = Some(n),
                    Err(_) => {
                        problem.get_or_insert_with(|| {
                            format!("`Content-Length` is not a number: `{}`", value.trim())
                        });
                    }
                }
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
    let Some(length) = length else {
        return Frame::Skipped(problem.unwrap_or_else(|| "no `Content-Length` header".to_owned()));
    };
    if length > MAX_FRAME {
        // Refused, and skipped without holding it, so the next frame is
        // found where it starts.
        let skipped =
            tokio::io::copy(&mut (&mut *input).take(length), &mut tokio::io::sink()).await;
        return match skipped {
            Ok(n) if n == length => Frame::Skipped(format!(
                "a body of {length} bytes, over the {} MiB limit",
                MAX_FRAME >> 20
            )),
            // The next read finds the end.
            _ => Frame::Skipped(format!(
                "a body of {length} bytes, over the {} MiB limit (the input ended inside it)",
                MAX_FRAME >> 20
            )),
        };
    }
    let mut body = Vec::new();
    match (&mut *input).take(length).read_to_end(&mut body).await {
        Ok(n) if n as u64 == length => {}
        _ => {
            return Frame::Skipped(format!(
                "the input ended {} bytes into a body of {length}",
                body.len()
            ));
        }
    }
    if let Some(problem) = problem {
        return Frame::Skipped(problem);
    }
    match check_body(&body) {
        Ok(exit) => Frame::Message(body, exit),
        Err(reason) => Frame::Skipped(reason),
    }
}

async fn skip_line(input: &mut (impl AsyncBufRead + Unpin)) -> std::io::Result<()> {
    loop {
        let buffer = input.fill_buf().await?;
        if buffer.is_empty() {
            return Ok(());
        }
        match buffer.iter().position(|&b| b == b'\n') {
            Some(at) => {
                input.consume(at + 1);
                return Ok(());
            }
            None => {
                let n = buffer.len();
                input.consume(n);
            }
        }
    }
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
    if let Err(error) = serde_json::from_str::<serde::de::IgnoredAny>(text) {
        return Err(format!("the body is not JSON: {error}"));
    }
    if serde_json::from_str::<Response>(text).is_ok() {
        Ok(false)
    } else if let Ok(request) = serde_json::from_str::<Request>(text) {
        Ok(request.method() == "exit" && request.id().is_none())
    } else {
        Err("the body is not a JSON-RPC 2.0 request, notification or response".to_owned())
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

    fn frame(body: &str) -> Vec<u8> {
        format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
    }

    const PING: &str = r#"{"jsonrpc":"2.0","id":1,"method":"shutdown"}"#;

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
        let mut input = vec![b'x'; (MAX_HEADER_LINE * 4) as usize];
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
