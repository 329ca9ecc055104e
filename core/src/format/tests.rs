use std::path::{Path, PathBuf};

use expect_test::{Expect, expect};
use proptest::prelude::*;

use super::*;

const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

/// Formats `text`, which must format, and asserts what every formatting
/// must keep: it is idempotent, means the same program, keeps every
/// comment, and leaves no trailing whitespace.
fn formatted(text: &str) -> String {
    let output = format(text).unwrap_or_else(|error| panic!("cannot format: {error:?}\n{text}"));
    assert_faithful(text, &output);
    output
}

fn assert_faithful(input: &str, output: &str) {
    assert_eq!(
        format(output).as_deref(),
        Ok(output),
        "formatting is not idempotent; the first output:\n{output}"
    );
    assert_eq!(
        ast_without_spans(input),
        ast_without_spans(output),
        "the output means another program:\n{output}"
    );
    assert_eq!(comments(input), comments(output), "{output}");
    for line in output.lines() {
        assert!(
            !line.ends_with([' ', '\t', '\r']),
            "trailing whitespace in {line:?}"
        );
    }
    assert!(
        output.is_empty() || (output.ends_with('\n') && !output.trim_end().is_empty()),
        "{output:?}"
    );
    assert!(!output.ends_with("\n\n") && !output.ends_with("\n\r\n"));
}

fn check(input: &str, expected: Expect) {
    expected.assert_eq(&formatted(input));
}

/// What [`format`] says about broken input: where and what.
fn check_error(input: &str, expected: Expect) {
    match format(input) {
        Ok(output) => panic!("formatted broken input:\n{output}"),
        Err(error) => {
            let span = error.span();
            expected.assert_eq(&std::format!("{}..{}: {error}", span.start, span.end));
        }
    }
}

/// The lowered syntax tree, printed, with every span `a..b` as `_`.
fn ast_without_spans(text: &str) -> String {
    let debug = std::format!("{:#?}", crate::syntax::parse(text).0);
    let bytes = debug.as_bytes();
    let digits_from = |i: usize| bytes[i..].iter().take_while(|b| b.is_ascii_digit()).count();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let start = digits_from(i);
        if start > 0 && bytes[i + start..].starts_with(b"..") {
            let end = digits_from(i + start + 2);
            if end > 0 {
                out.push(b'_');
                i += start + 2 + end;
                continue;
            }
        }
        let run = start.max(1);
        out.extend_from_slice(&bytes[i..i + run]);
        i += run;
    }
    String::from_utf8(out).expect("only ASCII digits and dots were removed")
}

/// Every comment of `text`, as the formatter promises to keep it.
fn comments(text: &str) -> Vec<String> {
    let tree = crate::syntax::parse_tree(&mut crate::syntax::parser(), text, None);
    tokens(&tree, text)
        .iter()
        .filter(|token| token.class.is_comment())
        .map(|token| comment_lines(token.text).collect::<Vec<_>>().join("\n"))
        .collect()
}

// ---------------------------------------------------------------------------
// The house example
// ---------------------------------------------------------------------------

#[test]
fn the_fig3_attacker_is_already_canonical() {
    assert_eq!(formatted(FIG3), FIG3);
}

#[test]
fn a_messy_fig3_attacker_becomes_the_sample() {
    // Tabs for indentation, the continuation line flush left, runs of blank
    // lines, trailing spaces and no final newline.
    let messy: String = FIG3
        .lines()
        .map(|line| {
            let line = line.trim_start();
            let line = if line.contains("//") {
                line.to_owned()
            } else {
                line.replace(" = ", "=").replace(", ", ",")
            };
            std::format!("\t\t{line}  \n")
        })
        .collect::<String>()
        .replace("\n\n", "\n\n\n\n");
    let messy = messy.trim_end();
    assert_eq!(formatted(messy), FIG3);
}

// ---------------------------------------------------------------------------
// Spaces
// ---------------------------------------------------------------------------

#[test]
fn operators_get_spaces_and_brackets_none() {
    check(
        r#"
machine M{states A,B;param p:num=-(1+2)*3 in[ -pi , pi ];transition{let v=vec2 ( p,-p ).x;if(!(v>=1)||v<2&&true){return A;}return B;}}
"#,
        expect![[r#"
            machine M {
              states A, B;
              param p: num = -(1 + 2) * 3 in [-pi, pi];
              transition {
                let v = vec2(p, -p).x;
                if (!(v >= 1) || v < 2 && true) {
                  return A;
                }
                return B;
              }
            }
        "#]],
    );
}

#[test]
fn unary_operators_stay_apart_from_binary_ones() {
    check(
        r#"
machine M {
  param p = 1- -2-- 3;
  param q = !!true;
}
"#,
        expect![[r#"
            machine M {
              param p = 1 - -2 - -3;
              param q = !!true;
            }
        "#]],
    );
}

#[test]
fn numbers_and_parentheses_stay_as_written() {
    check(
        r#"
machine M {
  param a = ((.5));
  param b = 1e-3 + 2.5E+2 + 080 + 0.50;
}
"#,
        expect![[r#"
            machine M {
              param a = ((.5));
              param b = 1e-3 + 2.5E+2 + 080 + 0.50;
            }
        "#]],
    );
}

// ---------------------------------------------------------------------------
// Lines and indentation
// ---------------------------------------------------------------------------

#[test]
fn one_declaration_and_one_statement_per_line() {
    check(
        r#"
machine M { states A; start A; input x: num; transition { let y = x; return A; return state; } }
"#,
        expect![[r#"
            machine M {
              states A;
              start A;
              input x: num;
              transition {
                let y = x;
                return A;
                return state;
              }
            }
        "#]],
    );
}

#[test]
fn indentation_is_two_spaces_per_brace() {
    check(
        "machine M {\n\tstates A;\n        transition {\n if (a) {\n\t\t\t\t\treturn A;\n}\n\t}\n    }\n",
        expect![[r#"
            machine M {
              states A;
              transition {
                if (a) {
                  return A;
                }
              }
            }
        "#]],
    );
}

#[test]
fn else_shares_the_line_of_the_closing_brace() {
    check(
        r#"
machine M {
  transition {
    if (a)
    {
      return A;
    }
    else if (b)
    {
      return B;
    }

    else { return C; }
  }
}
"#,
        expect![[r#"
            machine M {
              transition {
                if (a) {
                  return A;
                } else if (b) {
                  return B;
                } else {
                  return C;
                }
              }
            }
        "#]],
    );
}

#[test]
fn empty_bodies_close_on_their_line() {
    check(
        "machine M {\n\n}\nmachine N { transition {\n} }",
        expect![[r#"
            machine M {}
            machine N {
              transition {}
            }
        "#]],
    );
}

#[test]
fn blank_lines_are_kept_one_at_most_and_not_at_the_edges() {
    check(
        r#"


machine M {

  states A;
  states B;



  input x: num;
  transition {

    let y = x;


    return A;

  }

}


"#,
        expect![[r#"
            machine M {
              states A;
              states B;

              input x: num;
              transition {
                let y = x;

                return A;
              }
            }
        "#]],
    );
}

#[test]
fn line_breaks_inside_a_statement_become_continuation_lines() {
    check(
        r#"
machine M {
  states A,
 B,
         C;
  transition {
    if (a &&
b ||
            c) {
      let d = a
      + b;
      return A;
    }
  }
}
"#,
        expect![[r#"
            machine M {
              states A,
                  B,
                  C;
              transition {
                if (a &&
                    b ||
                    c) {
                  let d = a
                      + b;
                  return A;
                }
              }
            }
        "#]],
    );
}

#[test]
fn breaks_before_closing_tokens_and_around_tight_ones_are_joined() {
    check(
        r#"
machine M {
  param p = f
    (a
    , b
    )
    . x +
    -
    c
    ;
  transition {
    return A
    ;
  }
}
"#,
        expect![[r#"
            machine M {
              param p = f(a, b).x +
                  -c;
              transition {
                return A;
              }
            }
        "#]],
    );
}

#[test]
fn blank_lines_inside_a_statement_go() {
    check(
        "machine M {\n  param p = 1 +\n\n\n  2;\n}\n",
        expect![[r#"
            machine M {
              param p = 1 +
                  2;
            }
        "#]],
    );
}

// ---------------------------------------------------------------------------
// Comments
// ---------------------------------------------------------------------------

#[test]
fn trailing_comments_keep_the_spaces_before_them() {
    check(
        r#"
machine M {
  states A;      // aligned
  start A;       // with this one
    final A;// none before
  input x: num;	// a tab before
}
"#,
        expect![[r#"
            machine M {
              states A;      // aligned
              start A;       // with this one
              final A; // none before
              input x: num; // a tab before
            }
        "#]],
    );
}

#[test]
fn comments_on_their_own_line_follow_the_indentation() {
    check(
        r#"
// Before the machine.
machine M { // after a brace
// On its own line.
        states A;
      transition {
 // Before a statement.
            return A;
    // At the end of a block.
      }
  //
}
// After the machine.
"#,
        expect![[r#"
            // Before the machine.
            machine M { // after a brace
              // On its own line.
              states A;
              transition {
                // Before a statement.
                return A;
                // At the end of a block.
              }
              //
            }
            // After the machine.
        "#]],
    );
}

#[test]
fn doc_comments_stay_with_their_declaration() {
    check(
        r#"
///   The machine.   
machine M {
    /// Largest aim error.
      /// In radians.
  param aimMargin = pi / 50;
  ///Compact.
  //// Not documentation.
  input x: num;
}
"#,
        expect![[r#"
            ///   The machine.
            machine M {
              /// Largest aim error.
              /// In radians.
              param aimMargin = pi / 50;
              ///Compact.
              //// Not documentation.
              input x: num;
            }
        "#]],
    );
}

#[test]
fn block_comments_move_with_their_first_line() {
    check(
        r#"
machine M {
      /*
       * Over several lines.
       */
  states A;
/*
 * Flush left.
 */
  states B;
          /* Lines further left
  than the first stay put. */
  states C;
}
"#,
        expect![[r#"
            machine M {
              /*
               * Over several lines.
               */
              states A;
              /*
               * Flush left.
               */
              states B;
              /* Lines further left
              than the first stay put. */
              states C;
            }
        "#]],
    );
}

#[test]
fn block_comments_inside_a_line_stay_inside_it() {
    check(
        r#"
machine M {
  /* inside */   states A /* here */ , B;
  transition {
    let a = b /* the base */ + c;
    if (a/*condition*/) { return A; }
    return f(/* none */);
  }
}
"#,
        expect![[r#"
            machine M {
              /* inside */ states A /* here */, B;
              transition {
                let a = b /* the base */ + c;
                if (a /*condition*/) {
                  return A;
                }
                return f(/* none */);
              }
            }
        "#]],
    );
}

#[test]
fn a_line_comment_inside_a_statement_breaks_it() {
    check(
        r#"
machine M {
  transition {
    let a = b // the base
    + c;
    if (a // why
    ) {
      return A;
    }
    return f(x, // first
      y);
  }
}
"#,
        expect![[r#"
            machine M {
              transition {
                let a = b // the base
                    + c;
                if (a // why
                    ) {
                  return A;
                }
                return f(x, // first
                    y);
              }
            }
        "#]],
    );
}

#[test]
fn comments_between_a_brace_and_else() {
    check(
        r#"
machine M {
  transition {
    if (a) {
      return A;
    } // not a
    else if (b) {
      return B;
    } /* not b */ else {
      return C;
    }
  }
}
"#,
        expect![[r#"
            machine M {
              transition {
                if (a) {
                  return A;
                } // not a
                else if (b) {
                  return B;
                } /* not b */ else {
                  return C;
                }
              }
            }
        "#]],
    );
}

#[test]
fn code_after_a_trailing_comment_starts_a_line() {
    check(
        r#"
machine M {
  states A; /* a */ states B; /* b */
  /* c */ /* d */ states C;
}
"#,
        expect![[r#"
            machine M {
              states A; /* a */
              states B; /* b */
              /* c */ /* d */ states C;
            }
        "#]],
    );
}

// ---------------------------------------------------------------------------
// The file
// ---------------------------------------------------------------------------

#[test]
fn the_file_ends_with_one_newline() {
    assert_eq!(formatted("machine M {}"), "machine M {}\n");
    assert_eq!(formatted("machine M {}\n\n\n"), "machine M {}\n");
    assert_eq!(formatted("// only a comment"), "// only a comment\n");
    assert_eq!(formatted(""), "");
    assert_eq!(formatted(" \n\t\n"), "");
}

#[test]
fn crlf_line_endings_are_kept() {
    let text = "machine M {\r\n  states A;  // a\r\n  /* x\r\n   y */\r\n}\r\n";
    assert_eq!(formatted(text), text);
    assert_eq!(
        formatted("machine M {\r\nstates A;\r\n\r\n\r\n  transition {}}"),
        "machine M {\r\n  states A;\r\n\r\n  transition {}\r\n}\r\n"
    );
}

#[test]
fn mixed_line_endings_follow_the_first_line() {
    assert_eq!(
        formatted("machine M {\r\n  states A;\n}\n"),
        "machine M {\r\n  states A;\r\n}\r\n"
    );
    assert_eq!(
        formatted("machine M {\n  states A;\r\n}\r\n"),
        "machine M {\n  states A;\n}\n"
    );
}

#[test]
fn two_machines_are_formatted_both() {
    check(
        "machine A{states X;}\n\n\nmachine B{states Y;}",
        expect![[r#"
            machine A {
              states X;
            }

            machine B {
              states Y;
            }
        "#]],
    );
}

// ---------------------------------------------------------------------------
// Broken input
// ---------------------------------------------------------------------------

#[test]
fn syntax_errors_are_not_formatted() {
    check_error(
        "machine M {\n  states A, B\n  start A;\n}\n",
        expect!["28..33: expected `,` or `;`, found `start`"],
    );
    check_error("machine {}", expect!["8..9: expected a name, found `{`"]);
    check_error(
        "machine M { transition { return A } }",
        expect!["33..33: expected `;`, found `}`"],
    );
}

#[test]
fn the_first_of_several_syntax_errors_is_reported() {
    let text = "machine M {\n  input x num;\n  states A;\n  var y bool;\n}\n";
    let error = format(text).expect_err("broken");
    assert!(matches!(error, FormatError::Syntax(_)), "{error:?}");
    let first = crate::syntax::parse(text).1;
    assert!(first.len() > 1, "{first:?}");
    assert_eq!(error.span(), first[0].span);
}

// ---------------------------------------------------------------------------
// Every machine in the repository
// ---------------------------------------------------------------------------

fn rsm_files(folder: &Path, found: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(folder)
        .expect("read folder")
        .map(|entry| entry.expect("read entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rsm_files(&path, found);
        } else if path.extension().is_some_and(|ext| ext == "rsm") {
            found.push(path);
        }
    }
}

/// The sources of the grammar's corpus tests: the text between a test's
/// header and its `---` line.
fn corpus_sources(text: &str) -> Vec<String> {
    let mut sources = Vec::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        if !line.starts_with("====") {
            continue;
        }
        // The name and attributes, up to the closing `===` line.
        for line in lines.by_ref() {
            if line.starts_with("====") {
                break;
            }
        }
        let mut source = String::new();
        for line in lines.by_ref() {
            if line.starts_with("----") {
                break;
            }
            source.push_str(line);
            source.push('\n');
        }
        sources.push(source);
        // Skip the expected tree.
        while lines.peek().is_some_and(|line| !line.starts_with("====")) {
            lines.next();
        }
    }
    sources
}

#[test]
fn every_sample_and_grammar_fixture_formats_stably() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    rsm_files(&root.join("samples"), &mut files);
    rsm_files(&root.join("grammar/test"), &mut files);
    assert!(files.len() >= 6, "{files:?}");
    let mut sources: Vec<(String, String)> = files
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path).expect("read fixture");
            (path.display().to_string(), text)
        })
        .collect();
    let mut corpus = Vec::new();
    rsm_corpus(&root.join("grammar/test/corpus"), &mut corpus);
    for path in corpus {
        let text = std::fs::read_to_string(&path).expect("read corpus");
        for (i, source) in corpus_sources(&text).into_iter().enumerate() {
            sources.push((std::format!("{} #{i}", path.display()), source));
        }
    }

    let mut formatted_count = 0;
    for (name, text) in &sources {
        match format(text) {
            Ok(output) => {
                assert_faithful(text, &output);
                formatted_count += 1;
            }
            Err(FormatError::Syntax(_)) => {
                assert!(
                    !crate::syntax::parse(text).1.is_empty(),
                    "{name}: refused without a syntax error"
                );
            }
            Err(error) => panic!("{name}: {error:?}"),
        }
    }
    assert!(formatted_count > 40, "only {formatted_count} formatted");
}

fn rsm_corpus(folder: &Path, found: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(folder)
        .expect("read corpus folder")
        .map(|entry| entry.expect("read entry").path())
        .filter(|path| path.extension().is_some_and(|ext| ext == "txt"))
        .collect();
    entries.sort();
    found.extend(entries);
}

// ---------------------------------------------------------------------------
// Properties
// ---------------------------------------------------------------------------

/// A syntactically valid expression, as tokens. Types are not respected:
/// the formatter only sees syntax.
fn expression() -> BoxedStrategy<Vec<String>> {
    let leaf = prop::sample::select(vec![
        "a", "b", "maxDist", "1", "0.5", ".5", "1e-3", "2.5E+2", "80", "pi", "state", "true",
        "false",
    ])
    .prop_map(|token| vec![token.to_owned()]);
    leaf.prop_recursive(4, 32, 3, |inner| {
        let binary = prop::sample::select(vec![
            "||", "&&", "==", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/",
        ]);
        prop_oneof![
            (inner.clone(), binary, inner.clone())
                .prop_map(|(left, op, right)| { [left, vec![op.to_owned()], right].concat() }),
            (prop::sample::select(vec!["-", "!"]), inner.clone()).prop_map(|(op, operand)| [
                vec![op.to_owned()],
                operand
            ]
            .concat()),
            inner
                .clone()
                .prop_map(|e| [vec!["(".to_owned()], e, vec![")".to_owned()]].concat()),
            (
                prop::sample::select(vec!["abs", "vec2", "clamp", "f"]),
                prop::collection::vec(inner.clone(), 0..3),
            )
                .prop_map(|(function, args)| {
                    let mut tokens = vec![function.to_owned(), "(".to_owned()];
                    for (i, arg) in args.into_iter().enumerate() {
                        if i > 0 {
                            tokens.push(",".to_owned());
                        }
                        tokens.extend(arg);
                    }
                    tokens.push(")".to_owned());
                    tokens
                }),
            (inner, prop::sample::select(vec!["x", "y"])).prop_map(|(value, field)| [
                value,
                vec![".".to_owned(), field.to_owned()]
            ]
            .concat()),
        ]
    })
    .boxed()
}

fn words(text: &str) -> Vec<String> {
    text.split(' ').map(str::to_owned).collect()
}

/// A block of statements, nested up to `depth` deep.
fn block(depth: u32) -> BoxedStrategy<Vec<String>> {
    let simple = prop_oneof![
        expression().prop_map(|e| [words("let v ="), e, words(";")].concat()),
        expression().prop_map(|e| [words("return"), e, words(";")].concat()),
    ]
    .boxed();
    let statement = if depth == 0 {
        simple
    } else {
        let branch = (expression(), block(depth - 1));
        prop_oneof![
            3 => simple,
            1 => (
                branch.clone(),
                prop::collection::vec(branch, 0..2),
                prop::option::of(block(depth - 1)),
            )
                .prop_map(|((condition, consequence), else_ifs, otherwise)| {
                    let mut tokens = [words("if ("), condition, words(")"), consequence].concat();
                    for (condition, consequence) in else_ifs {
                        tokens.extend([words("else if ("), condition, words(")"), consequence].concat());
                    }
                    if let Some(otherwise) = otherwise {
                        tokens.extend([words("else"), otherwise].concat());
                    }
                    tokens
                }),
        ]
        .boxed()
    };
    prop::collection::vec(statement, 0..4)
        .prop_map(|statements| [words("{"), statements.concat(), words("}")].concat())
        .boxed()
}

fn declaration() -> impl Strategy<Value = Vec<String>> {
    prop_oneof![
        Just(words("states A , B ;")),
        Just(words("start A ;")),
        Just(words("final A , B ;")),
        Just(words("input x : vec2 ;")),
        Just(words("var y : num ;")),
        (
            any::<bool>(),
            expression(),
            prop::option::of((expression(), expression()))
        )
            .prop_map(|(typed, value, bounds)| {
                let mut tokens = words("param p");
                if typed {
                    tokens.extend(words(": num"));
                }
                tokens.push("=".to_owned());
                tokens.extend(value);
                if let Some((lo, hi)) = bounds {
                    tokens.extend([words("in ["), lo, words(","), hi, words("]")].concat());
                }
                tokens.push(";".to_owned());
                tokens
            }),
        block(2).prop_map(|body| [words("transition"), body].concat()),
    ]
}

/// A machine, as tokens.
fn machine() -> impl Strategy<Value = Vec<String>> {
    prop::collection::vec(declaration(), 0..6)
        .prop_map(|declarations| [words("machine M {"), declarations.concat(), words("}")].concat())
}

/// What may go between two tokens: whitespace of every kind, and comments.
const SEPARATORS: &[&str] = &[
    " ",
    "",
    "  ",
    "\n",
    "\t",
    "\n\n\n",
    " \n\t ",
    "\r\n",
    "   // c\n",
    " /* b */ ",
    "\n/// d\n",
    "\n    /* one\n       two */\n",
];

fn is_word_byte(byte: u8) -> bool {
    byte.is_ascii_alphanumeric() || byte == b'_' || byte == b'.'
}

/// The tokens joined by the separators, cycling through `choices`. No
/// separator (`""`) is used where the two tokens would run together.
fn join(tokens: &[String], choices: &[usize]) -> String {
    let mut text = String::new();
    for (i, token) in tokens.iter().enumerate() {
        if i > 0 {
            let mut separator = SEPARATORS[choices[i % choices.len()] % SEPARATORS.len()];
            let last = text.as_bytes().last().copied().unwrap_or(b' ');
            let first = token.as_bytes()[0];
            let fuses = (is_word_byte(last) && is_word_byte(first))
                || (last == b'/' && (first == b'/' || first == b'*'));
            if separator.is_empty() && fuses {
                separator = " ";
            }
            text.push_str(separator);
        }
        text.push_str(token);
    }
    text
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn generated_machines_format_faithfully_and_idempotently(
        tokens in machine(),
        choices in prop::collection::vec(0..SEPARATORS.len(), 1..40),
    ) {
        let text = join(&tokens, &choices);
        let errors = crate::syntax::parse(&text).1;
        prop_assert!(errors.is_empty(), "the generator made broken text: {:?}\n{}", errors, text);
        formatted(&text);
    }

    #[test]
    fn spaces_and_tabs_within_lines_do_not_change_the_layout(
        tokens in machine(),
        choices in prop::collection::vec(0..4usize, 1..40),
    ) {
        // Separators 0, 1 and 2 are " ", "" and "  "; 4 is a tab.
        let spaced = join(&tokens, &[0]);
        let squeezed: Vec<usize> = choices.iter().map(|&c| if c == 3 { 4 } else { c }).collect();
        let messy = join(&tokens, &squeezed);
        prop_assert_eq!(formatted(&messy), formatted(&spaced));
    }

    #[test]
    fn mutated_samples_never_panic_and_format_only_when_they_parse(
        cuts in prop::collection::vec((0..FIG3.len(), 0..6usize, prop::sample::select(vec![
            "", "{", "}", "(", ")", ";", ",", "\n", "//", "/*", "*/", "///", "else", "if",
        ])), 1..4),
    ) {
        let mut text = FIG3.to_owned();
        for (at, len, insert) in cuts {
            let at = at.min(text.len());
            let end = (at + len).min(text.len());
            text.replace_range(at..end, insert);
        }
        match format(&text) {
            Ok(output) => assert_faithful(&text, &output),
            Err(FormatError::Syntax(_)) => {
                prop_assert!(!crate::syntax::parse(&text).1.is_empty());
            }
            Err(error) => prop_assert!(false, "{:?}\n{}", error, text),
        }
    }

    #[test]
    fn arbitrary_text_never_panics(text in "[a-z{}();,.=<>!&|+*/ \n\t\r-]{0,80}") {
        if let Ok(output) = format(&text) {
            assert_faithful(&text, &output);
        }
    }
}
