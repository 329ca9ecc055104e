//! Front-end tests: one inline fixture per diagnostic, snapshotted as text.
//!
//! Each snapshot lists the diagnostics as `severity[code] line:col: message`,
//! then the underlined text, labels, notes and fix, so that a reviewer reads
//! what a user would see. `UPDATE_EXPECT=1 cargo test` refreshes them.

use expect_test::{Expect, expect};

use crate::span::{LineIndex, Span};

fn render(text: &str) -> String {
    let analysis = crate::analyze(text);
    let index = LineIndex::new(text);
    let at = |span: Span| {
        let start = index.line_col(text, span.start);
        format!("{}:{}", start.line, start.column)
    };
    let mut out = String::new();
    for d in &analysis.diagnostics {
        out += &format!(
            "{}[{}] {}: {}\n",
            d.severity.as_str(),
            d.code,
            at(d.span),
            d.message
        );
        out += &format!("  at `{}`", &text[d.span.range()]);
        if let Some(label) = &d.span_label {
            out += &format!(": {label}");
        }
        out += "\n";
        for label in &d.labels {
            out += &format!(
                "  {} `{}`: {}\n",
                at(label.span),
                &text[label.span.range()],
                label.message
            );
        }
        for note in &d.notes {
            out += &format!("  note: {note}\n");
        }
        if let Some(fix) = &d.fix {
            let edits: Vec<String> = fix
                .edits
                .iter()
                .map(|e| format!("{} {:?}", at(e.span), e.new_text))
                .collect();
            out += &format!("  fix: {} ({})\n", fix.message, edits.join(", "));
        }
    }
    if out.is_empty() {
        out = "ok\n".to_owned();
    }
    out
}

fn check(text: &str, expect: Expect) {
    expect.assert_eq(&render(text));
}

/// Wraps a transition body in a small machine with one of each kind.
fn body(transition: &str) -> String {
    format!(
        "machine M {{
  states A, B;
  input p: vec2;
  input x: num;
  input flag: bool;
  var v: num;
  param k = 1;
  transition {{
{transition}
  }}
}}
"
    )
}

#[test]
fn fig3_sample_has_only_its_unrepairable_note() {
    check(
        include_str!("../../../samples/fig3/attacker.rsm"),
        expect![[r#"
            info[unrepairable-parameter] 19:9: parameter `viewAng` cannot be repaired: it reaches `sin`, which the solver cannot reason about exactly
              at `viewAng`: kept at its current value in every repair
              30:7 `let maxYLoc = maxDist * sin(viewAng);`: flows into `maxYLoc`
              30:31 `sin(viewAng)`: `sin` is transcendental
              note: repairs treat it as a constant; the other parameters are repaired around it
        "#]],
    );
}

#[test]
fn syntax_error_missing_semicolon() {
    check(
        "machine M {\n  states A, B\n  transition { return A; }\n}\n",
        expect![[r#"
            error[syntax-error] 3:3: expected `,` or `;`, found `transition`
              at `transition`: unexpected `transition`
              3:3 `transition { return A`: the parser skipped this text
        "#]],
    );
}

#[test]
fn syntax_error_unexpected_token() {
    check(
        "machine M {\n  states A;\n  transition { return A; ) }\n}\n",
        expect![[r#"
        error[syntax-error] 3:26: expected a statement or `}`, found `)`
          at `)`: unexpected `)`
    "#]],
    );
}

#[test]
fn syntax_error_missing_expression() {
    check(
        &body("    let y = ;\n    return A;"),
        expect![[r#"
        error[syntax-error] 9:12: expected an expression, found `;`
          at ``: expected an expression here
    "#]],
    );
}

#[test]
fn syntax_error_unclosed_machine() {
    check(
        "machine M {\n  states A;\n  transition { return A; }\n",
        expect![[r#"
        error[syntax-error] 3:27: expected `}`, found end of file
          at ``: expected `}` here
    "#]],
    );
}

#[test]
fn syntax_error_garbage_declaration() {
    check(
        "machine M {\n  states A;\n  paramm k = 1;\n  transition { return A; }\n}\n",
        expect![[r#"
        error[syntax-error] 3:3: expected a declaration or `}`, found `paramm`
          at `paramm`: unexpected `paramm`
          3:3 `paramm k = 1;`: the parser skipped this text
    "#]],
    );
}

#[test]
fn missing_machine() {
    check(
        "// nothing here\n",
        expect![[r#"
        error[missing-machine] 1:1: expected a `machine` declaration
          at ``
          note: an .rsm file holds one machine: `machine Name { states A; transition { ... } }`
    "#]],
    );
}

#[test]
fn duplicate_machine() {
    check(
        "machine M { states A; transition { return A; } }\nmachine N { states B; transition { return B; } }\n",
        expect![[r#"
            error[duplicate-machine] 2:9: a file holds exactly one machine
              at `N`: second machine
              1:9 `M`: first machine
              note: move each machine into a file of its own
        "#]],
    );
}

#[test]
fn missing_states() {
    check(
        "machine M { transition { return state; } }\n",
        expect![[r#"
        error[missing-states] 1:9: machine `M` declares no states
          at `M`
          note: declare them with `states A, B, C;`
    "#]],
    );
}

#[test]
fn missing_transition() {
    check(
        "machine M { states A; }\n",
        expect![[r#"
        error[missing-transition] 1:9: machine `M` has no `transition`
          at `M`
          note: add the transition function: `transition { ... return STATE; }`
    "#]],
    );
}

#[test]
fn duplicate_transition() {
    check(
        "machine M {\n  states A;\n  transition { return A; }\n  transition { return A; }\n}\n",
        expect![[r#"
        error[duplicate-transition] 4:3: a machine has exactly one `transition`
          at `transition`: second `transition`
          3:3 `transition`: first `transition`
          note: merge the two into one transition function
    "#]],
    );
}

#[test]
fn duplicate_start() {
    check(
        "machine M {\n  states A, B;\n  start A;\n  start B;\n  transition { return B; }\n}\n",
        expect![[r#"
        error[duplicate-start] 4:3: the start state is declared twice
          at `start B;`
          3:9 `A`: first declared here
    "#]],
    );
}

#[test]
fn duplicate_declaration_across_kinds() {
    check(
        "machine M {\n  states A, B;\n  param B = 1;\n  input A: num;\n  transition { return B; }\n}\n",
        expect![[r#"
            error[duplicate-declaration] 3:9: the name `B` is declared more than once
              at `B`: declared again here as a parameter
              2:13 `B`: first declared here as a state
              note: names are unique across states, inputs, vars and parameters
            error[duplicate-declaration] 4:9: the name `A` is declared more than once
              at `A`: declared again here as an input
              2:10 `A`: first declared here as a state
              note: names are unique across states, inputs, vars and parameters
        "#]],
    );
}

#[test]
fn let_shadows_declaration() {
    check(
        &body("    let k = 2;\n    if (k > x) { return B; }"),
        expect![[r#"
        warning[unused-declaration] 3:9: input `p` is never used
          at `p`
        warning[unused-declaration] 5:9: input `flag` is never used
          at `flag`
        warning[unused-declaration] 6:7: var `v` is never used
          at `v`
        error[shadowed-name] 9:9: `let k` shadows a parameter of the same name
          at `k`
          7:9 `k`: declared here
          note: a `let` may not reuse the name of a declaration: rename it
        warning[unused-declaration] 9:9: `let k` is never used
          at `k`
    "#]],
    );
}

#[test]
fn let_shadows_let() {
    check(
        &body(
            "    let y = 1;\n    if (x > 0) {\n      let y = 2;\n      if (y > x) { return B; }\n    }",
        ),
        expect![[r#"
        warning[unused-declaration] 3:9: input `p` is never used
          at `p`
        warning[unused-declaration] 5:9: input `flag` is never used
          at `flag`
        warning[unused-declaration] 6:7: var `v` is never used
          at `v`
        warning[unused-declaration] 7:9: parameter `k` is never used
          at `k`
          note: the transition function does not read it, so no repair can change it
        error[shadowed-name] 11:11: `y` is already defined in this scope
          at `y`
          9:9 `y`: first defined here
          note: `let`s are immutable and may not be shadowed: rename one of them
        warning[unused-declaration] 11:11: `let y` is never used
          at `y`
    "#]],
    );
}

#[test]
fn lets_in_sibling_blocks_may_share_a_name() {
    check(
        &body(
            "    if (x > 0) {\n      let y = 2;\n      if (y > k) { return B; }\n    } else {\n      let y = 3;\n      if (y > k && flag && v > p.x) { return A; }\n    }",
        ),
        expect![[r#"
            ok
        "#]],
    );
}

#[test]
fn unknown_name_with_suggestion() {
    check(
        &body("    let dist = norm(p);\n    if (dsit > k && flag && v > x) { return B; }"),
        expect![[r#"
        warning[unused-declaration] 9:9: `let dist` is never used
          at `dist`
        error[unknown-name] 10:9: unknown name `dsit`
          at `dsit`: not declared, and no `let` of this name is in scope
          note: a name with a similar spelling is in scope: `dist`
          fix: replace with `dist` (10:9 "dist")
    "#]],
    );
}

#[test]
fn unknown_name_without_suggestion() {
    check(
        &body("    if (speed > k && flag && v > x && p.x > 0) { return B; }"),
        expect![[r#"
        error[unknown-name] 9:9: unknown name `speed`
          at `speed`: not declared, and no `let` of this name is in scope
    "#]],
    );
}

#[test]
fn let_is_not_visible_outside_its_block() {
    check(
        &body(
            "    if (x > 0) {\n      let y = 2;\n    }\n    if (y > k && flag && v > p.x) { return B; }",
        ),
        expect![[r#"
            warning[unused-declaration] 10:11: `let y` is never used
              at `y`
            error[unknown-name] 12:9: unknown name `y`
              at `y`: not declared, and no `let` of this name is in scope
        "#]],
    );
}

#[test]
fn builtin_used_as_a_value() {
    check(
        &body("    if (sin > k && flag && v > x && p.x > 0) { return B; }"),
        expect![[r#"
        error[unknown-name] 9:9: unknown name `sin`
          at `sin`: not declared, and no `let` of this name is in scope
          note: `sin` is a built-in function: call it, as in `sin(x)`
    "#]],
    );
}

#[test]
fn unknown_state_in_start_and_final() {
    check(
        "machine M {\n  states A, B;\n  start C;\n  final Bb;\n  transition { return B; }\n}\n",
        expect![[r#"
        error[unknown-state] 3:9: unknown state `C`
          at `C`: `start` names no declared state
          note: the states are `A` and `B`
        error[unknown-state] 4:9: unknown state `Bb`
          at `Bb`: `final` names no declared state
          note: a state with a similar name exists: `B`
          fix: replace with `B` (4:9 "B")
    "#]],
    );
}

#[test]
fn start_names_a_parameter() {
    check(
        "machine M {\n  states A, B;\n  param k = 1;\n  start k;\n  transition { if (k > 0) { return B; } }\n}\n",
        expect![[r#"
        error[unknown-state] 4:9: `start` needs a state, but `k` is a parameter
          at `k`
          3:9 `k`: declared here
    "#]],
    );
}

#[test]
fn unknown_state_in_return_with_suggestion() {
    check(
        &body("    if (x > k && flag && v > p.x) { return BB; }"),
        expect![[r#"
        warning[unreachable-state] 2:13: state `B` is never entered
          at `B`
          note: no `return` names it and it is not the start state
        error[unknown-name] 9:44: unknown state `BB`
          at `BB`: no state of this name is declared
          note: a state with a similar name exists: `B`
          fix: replace with `B` (9:44 "B")
    "#]],
    );
}

#[test]
fn unknown_state_in_return_offers_to_declare_it() {
    check(
        &body("    if (x > k && flag && v > p.x) { return KICK; }\n    return B;"),
        expect![[r#"
        error[unknown-name] 9:44: unknown state `KICK`
          at `KICK`: no state of this name is declared
          note: the states are `A` and `B`
          fix: declare state `KICK` (2:14 ", KICK")
    "#]],
    );
}

#[test]
fn unknown_function() {
    check(
        &body("    if (sine(x) > k && flag && v > p.x) { return B; }"),
        expect![[r#"
        error[unknown-function] 9:9: unknown function `sine`
          at `sine`: not a built-in function
          note: a built-in with a similar name exists: `sin`
          fix: replace with `sin` (9:9 "sin")
    "#]],
    );
}

#[test]
fn calling_a_parameter() {
    check(
        &body("    if (k(x) > 0 && flag && v > p.x) { return B; }"),
        expect![[r#"
        warning[unused-declaration] 7:9: parameter `k` is never used
          at `k`
          note: the transition function does not read it, so no repair can change it
        error[unknown-function] 9:9: `k` is a parameter, not a function
          at `k`
          7:9 `k`: declared here
    "#]],
    );
}

#[test]
fn unknown_field() {
    check(
        &body("    if (p.z > k && x.x > 0 && flag && v > 0) { return B; }"),
        expect![[r#"
        error[unknown-field] 9:11: no field `z` on a `vec2`
          at `z`
          note: a `vec2` has the fields `x` and `y`
        error[unknown-field] 9:22: a `num` has no field `x`
          at `x`
          9:20 `x`: this is a `num`
          note: only `vec2` values have fields (`x` and `y`)
    "#]],
    );
}

#[test]
fn wrong_argument_count() {
    check(
        &body("    if (atan2(x) > k && min(x, v, 3) > 0 && flag && p.x > 0) { return B; }"),
        expect![[r#"
        error[wrong-argument-count] 9:9: `atan2` takes 2 arguments but 1 was given
          at `atan2(x)`
          9:9 `atan2`: `atan2(num, num) -> num`
        error[wrong-argument-count] 9:25: `min` takes 2 arguments but 3 were given
          at `min(x, v, 3)`
          9:25 `min`: `min(num, num) -> num`
    "#]],
    );
}

#[test]
fn type_mismatch_in_arguments() {
    check(
        &body("    if (sin(p) > k && dot(p, x) > 0 && flag && v > 0) { return B; }"),
        expect![[r#"
        error[type-mismatch] 9:13: expected `num`, found `vec2`
          at `p`: argument 1 of `sin`
          9:9 `sin`: `sin(num) -> num`
        error[type-mismatch] 9:30: expected `vec2`, found `num`
          at `x`: argument 2 of `dot`
          9:23 `dot`: `dot(vec2, vec2) -> num`
    "#]],
    );
}

#[test]
fn type_mismatch_in_arithmetic() {
    check(
        &body(
            "    let a = p + x;\n    let b = p * p;\n    let c = x / p;\n    let d = -flag;\n    let e = !x;\n    if (a.x > k && b > 0 && c > 0 && d && e && v > 0) { return B; }",
        ),
        expect![[r#"
            error[type-mismatch] 9:13: cannot add a `vec2` and a `num`
              at `p + x`
              9:13 `p`: this is a `vec2`
              9:17 `x`: this is a `num`
              note: `+` and `-` take two `num`s or two `vec2`s
            error[type-mismatch] 10:13: cannot multiply a `vec2` by a `vec2`
              at `p * p`
              10:13 `p`: this is a `vec2`
              10:17 `p`: this is a `vec2`
              note: `*` scales a `vec2` by a `num`; for two vectors use `dot(a, b)` or `cross(a, b)`
            error[type-mismatch] 11:13: cannot divide a `num` by a `vec2`
              at `x / p`
              11:13 `x`: this is a `num`
              11:17 `p`: this is a `vec2`
              note: `/` divides a `num` or a `vec2` by a `num`
            error[type-mismatch] 12:13: cannot negate a `bool`
              at `-flag`
              12:14 `flag`: this is a `bool`
              note: unary `-` applies to `num` and `vec2`
              note: use `!` to negate a `bool`
            error[type-mismatch] 13:13: cannot apply `!` to a `num`
              at `!x`
              13:14 `x`: this is a `num`
              note: `!` applies to `bool`
        "#]],
    );
}

#[test]
fn type_mismatch_in_conditions() {
    check(
        &body(
            "    if (x + k) { return B; }\n    if (flag && v) { return A; }\n    if (p < x) { return A; }",
        ),
        expect![[r#"
        error[type-mismatch] 9:9: expected `bool`, found `num`
          at `x + k`: the condition of an `if` must be a `bool`
        error[type-mismatch] 10:17: expected `bool`, found `num`
          at `v`: operand of `&&`
          10:14 `&&`: `&&` joins two `bool`s
        error[type-mismatch] 11:9: expected `num`, found `vec2`
          at `p`: operand of `<`
          note: ordering comparisons apply to `num` only
    "#]],
    );
}

#[test]
fn type_mismatch_in_equality() {
    check(
        &body("    if (x == flag || p == p || state == A && v == k) { return B; }"),
        expect![[r#"
        error[type-mismatch] 9:9: cannot compare a `num` with a `bool`
          at `x == flag`
          9:9 `x`: this is a `num`
          9:14 `flag`: this is a `bool`
        error[type-mismatch] 9:24: `==` does not compare `vec2`s
          at `==`
          note: `==` and `!=` compare `num`s, `bool`s and states; compare the fields, as in `a.x == b.x`
    "#]],
    );
}

#[test]
fn vector_arithmetic_types_check() {
    check(
        &body(
            "    let q = 2 * p - p / 2 + -p * x;\n    if (dot(q, p) > k && cross(p, vec2(1, 0)) < v && norm(q) > 0 && flag) { return B; }",
        ),
        expect![[r#"
            ok
        "#]],
    );
}

#[test]
fn return_not_state() {
    check(
        &body("    if (x > k && flag && v > p.x) { return x; }\n    return B;"),
        expect![[r#"
        error[return-not-state] 9:44: `return` needs a state, found `num`
          at `x`: this is a `num`
          note: return one of the states `A` and `B`, or `state` to stay
    "#]],
    );
}

#[test]
fn chained_comparison() {
    check(
        &body("    if (0 < x < k && flag && v > p.x) { return B; }"),
        expect![[r#"
        error[chained-comparison] 9:9: comparison operators cannot be chained
          at `0 < x < k`
          9:15 `<`: second comparison
          note: join two comparisons with `&&`: `a < b && b < c`
    "#]],
    );
}

#[test]
fn parenthesized_comparison_is_not_chained() {
    check(
        &body("    if ((0 < x) == flag && v > k && p.x > 0) { return B; }"),
        expect![[r#"
        ok
    "#]],
    );
}

#[test]
fn param_not_constant() {
    check(
        "machine M {\n  states A, B;\n  input x: num;\n  param k = x * 2;\n  param j = sin(1) in [0, k];\n  transition { if (x > k + j) { return B; } }\n}\n",
        expect![[r#"
        error[not-constant] 4:13: parameter values and bounds must be constants
          at `x`: `x` is an input
          note: a constant is built from numbers, `pi`, unary `-`, `+ - * /` and parentheses
        error[not-constant] 5:13: parameter values and bounds must be constants
          at `sin(1)`: calls (here to `sin`) are not allowed in a constant
          note: a constant is built from numbers, `pi`, unary `-`, `+ - * /` and parentheses
        error[not-constant] 5:27: parameter values and bounds must be constants
          at `k`: `k` is a parameter
          note: a constant is built from numbers, `pi`, unary `-`, `+ - * /` and parentheses
    "#]],
    );
}

#[test]
fn param_invalid_constant() {
    check(
        "machine M {\n  states A, B;\n  param k = 1 / (2 - 2);\n  param j = 1e400;\n  transition { if (j > k) { return B; } }\n}\n",
        expect![[r#"
        error[invalid-constant] 3:13: division by zero in a constant
          at `1 / (2 - 2)`
          3:17 `(2 - 2)`: this is zero
        error[invalid-constant] 4:13: this constant is not a finite number
          at `1e400`: evaluates to inf
    "#]],
    );
}

#[test]
fn param_with_non_num_type() {
    check(
        "machine M {\n  states A, B;\n  param k: bool = 1;\n  transition { if (k > 0) { return B; } }\n}\n",
        expect![[r#"
        error[type-mismatch] 3:12: expected `num`, found `bool`
          at `bool`: parameters are real numbers
          note: write `param NAME = VALUE;` or `param NAME: num = VALUE;`
    "#]],
    );
}

#[test]
fn invalid_bounds() {
    check(
        "machine M {\n  states A, B;\n  param k = 1 in [5, -pi];\n  transition { if (k > 0) { return B; } }\n}\n",
        expect![[r#"
        error[invalid-bounds] 3:15: the lower bound 5 is greater than the upper bound -3.141592653589793
          at `in [5, -pi]`
          3:19 `5`: lower bound
          3:22 `-pi`: upper bound
          note: bounds are written `in [LO, HI]` with LO ≤ HI
    "#]],
    );
}

#[test]
fn param_out_of_bounds() {
    check(
        "machine M {\n  states A, B;\n  param k = 600 in [0, 500];\n  param j = -0.5 in [-1, 1];\n  transition { if (k > j) { return B; } }\n}\n",
        expect![[r#"
        error[param-out-of-bounds] 3:13: the value 600 of `k` is outside its bounds [0, 500]
          at `600`
          3:17 `in [0, 500]`: the bounds
          note: change the value or widen the bounds
    "#]],
    );
}

#[test]
fn unused_declarations() {
    check(
        "machine M {\n  states A, B;\n  input x: num;\n  input unusedInput: vec2;\n  var unusedVar: bool;\n  param unusedParam = 3;\n  transition {\n    let unusedLet = x * 2;\n    if (x > 0) { return B; }\n  }\n}\n",
        expect![[r#"
            warning[unused-declaration] 4:9: input `unusedInput` is never used
              at `unusedInput`
            warning[unused-declaration] 5:7: var `unusedVar` is never used
              at `unusedVar`
            warning[unused-declaration] 6:9: parameter `unusedParam` is never used
              at `unusedParam`
              note: the transition function does not read it, so no repair can change it
            warning[unused-declaration] 8:9: `let unusedLet` is never used
              at `unusedLet`
        "#]],
    );
}

#[test]
fn unreachable_state() {
    check(
        "machine M {\n  states A, B, C;\n  final C;\n  transition { return B; }\n}\n",
        expect![[r#"
        warning[unreachable-state] 2:16: state `C` is never entered
          at `C`
          note: no `return` names it and it is not the start state
    "#]],
    );
}

#[test]
fn start_state_is_reachable() {
    check(
        "machine M {\n  states A, B;\n  start B;\n  transition { return A; }\n}\n",
        expect![[r#"
        ok
    "#]],
    );
}

#[test]
fn unreachable_code() {
    check(
        &body(
            "    if (x > k) { return B; } else { return A; }\n    if (flag && v > p.x) { return B; }\n    return A;",
        ),
        expect![[r#"
        warning[unreachable-code] 10:5: unreachable code
          at `if (flag && v > p.x) { return B; }
            return A;`: this never runs
          9:5 `if (x > k) { return B; } else { return A; }`: every path through this returns
    "#]],
    );
}

#[test]
fn syntax_errors_silence_lints() {
    check(
        "machine M {\n  states A, B;\n  input x: num;\n  transition { if (x > ) { return B; } }\n}\n",
        expect![[r#"
        error[syntax-error] 4:23: expected an expression, found `)`
          at ``: expected an expression here
    "#]],
    );
}

#[test]
fn doc_comments_attach_to_the_next_declaration() {
    let analysis = crate::analyze(
        "/// The machine.\nmachine M {\n  states A;\n  /// Gain.\n  /// In metres.\n  param k = 1;\n  // not a doc\n  param j = 2;\n  transition { if (k > j) { return A; } }\n}\n",
    );
    let machine = analysis.machine.expect("a machine");
    assert_eq!(machine.docs.as_deref(), Some("The machine."));
    assert_eq!(machine.params[0].docs.as_deref(), Some("Gain.\nIn metres."));
    assert_eq!(machine.params[1].docs, None);
}

#[test]
fn constants_evaluate() {
    let analysis = crate::analyze(
        "machine M {\n  states A;\n  param a = pi / 50;\n  param b = -(2 + 3) * .5 in [-10, 2.5E+2];\n  param c = 1e-3;\n  transition { if (a + b + c > 0) { return A; } }\n}\n",
    );
    assert_eq!(analysis.diagnostics, vec![]);
    let machine = analysis.machine.expect("a machine");
    let values: Vec<f64> = machine.params.iter().map(|p| p.value).collect();
    assert_eq!(values, vec![std::f64::consts::PI / 50.0, -2.5, 0.001]);
    let bounds = machine.params[1].bounds.expect("bounds");
    assert_eq!((bounds.lo, bounds.hi), (-10.0, 250.0));
}

#[test]
fn keyword_as_name() {
    check(
        "machine M {\n  states A, start;\n  transition {\n    let if = 1;\n    return A;\n  }\n}\n",
        expect![[r#"
        error[keyword-as-name] 2:13: `start` is a keyword and cannot be used as a name
          at `start`
          note: the keywords are `machine`, `states`, `start`, `final`, `input`, `var`, `param`, `transition`, `let`, `if`, `else`, `return`, `state`, `true`, `false`, `in`, `pi`, `num`, `bool` and `vec2`
        error[keyword-as-name] 4:9: `if` is a keyword and cannot be used as a name
          at `if`
          note: the keywords are `machine`, `states`, `start`, `final`, `input`, `var`, `param`, `transition`, `let`, `if`, `else`, `return`, `state`, `true`, `false`, `in`, `pi`, `num`, `bool` and `vec2`
        warning[unused-declaration] 4:9: `let if` is never used
          at `if`
    "#]],
    );
}

#[test]
fn syntax_errors_do_not_make_lost_names_unknown() {
    check(
        "machine M {\n  states A, B\n  param k = 1;\n  transition {\n    if (k > 0) { return B; }\n  }\n}\n",
        expect![[r#"
        error[syntax-error] 3:3: expected `,` or `;`, found `param`
          at `param`: unexpected `param`
          3:3 `param k = 1`: the parser skipped this text
    "#]],
    );
}

/// Every `## code` section of docs/diagnostics.md has an example that gives
/// that code, so the documentation cannot drift from the checker.
#[test]
fn documented_examples_give_their_code() {
    let docs = include_str!("../../../docs/diagnostics.md");
    let mut documented = Vec::new();
    for section in docs.split("\n## ").skip(1) {
        let code = section
            .lines()
            .next()
            .unwrap_or_default()
            .trim()
            .trim_matches('`');
        let Some(known) = crate::diagnostic::Code::ALL
            .iter()
            .find(|c| c.as_str() == code)
        else {
            continue;
        };
        documented.push(*known);
        // No small example nests 10,000 levels: `too_deep_*` below and the
        // hostile suite check it.
        if *known == crate::diagnostic::Code::TooDeep {
            continue;
        }
        // The server's cap, and invisible characters the example would have
        // to hold: the hostile suite and syntax::errors check them.
        if matches!(
            *known,
            crate::diagnostic::Code::TooLarge
                | crate::diagnostic::Code::TextDirectionControl
                | crate::diagnostic::Code::LineEndings
        ) {
            continue;
        }
        // Project-file codes are shown with a srtr.toml example; the
        // binary's tests check those.
        if !section.contains("```rsm\n") && section.contains("```toml\n") {
            continue;
        }
        let example = section
            .split("```rsm\n")
            .nth(1)
            .and_then(|rest| rest.split("```").next())
            .unwrap_or_else(|| panic!("`{code}` has no rsm example"));
        let analysis = crate::analyze(example);
        assert!(
            analysis.diagnostics.iter().any(|d| d.code == *known),
            "the example of `{code}` gives {:?}",
            analysis
                .diagnostics
                .iter()
                .map(|d| d.code.as_str())
                .collect::<Vec<_>>()
        );
    }
    for code in crate::diagnostic::Code::ALL {
        assert!(
            documented.contains(code),
            "`{code}` is not documented in docs/diagnostics.md"
        );
    }
}

/// `f` on a thread with the stack every analysing thread gets.
fn with_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(crate::syntax::STACK_SIZE)
        .spawn(f)
        .expect("spawns")
        .join()
        .expect("no panic")
}

fn parenthesized(n: usize) -> String {
    format!(
        "machine M {{\n  states A, B;\n  input x: num;\n  transition {{\n    if ({}x{} > 0) {{ return B; }}\n    return A;\n  }}\n}}\n",
        "(".repeat(n),
        ")".repeat(n)
    )
}

fn too_deep(analysis: &crate::Analysis) -> Vec<&crate::diagnostic::Diagnostic> {
    analysis
        .diagnostics
        .iter()
        .filter(|d| d.code == crate::diagnostic::Code::TooDeep)
        .collect()
}

#[test]
fn too_deep_is_one_error_past_the_limit_and_none_within_it() {
    with_stack(|| {
        let within = crate::analyze(&parenthesized(crate::syntax::MAX_DEPTH - 10));
        assert!(too_deep(&within).is_empty());
        assert!(within.runnable().is_some(), "{:?}", within.diagnostics);

        let text = parenthesized(3 * crate::syntax::MAX_DEPTH);
        let past = crate::analyze(&text);
        let deep = too_deep(&past);
        assert_eq!(deep.len(), 1);
        assert_eq!(deep[0].severity, crate::diagnostic::Severity::Error);
        assert_eq!(
            deep[0].message,
            "this nests deeper than 10000 levels, the most srtr analyses"
        );
        // At the first node past the limit: inside the parentheses.
        assert!(text[deep[0].span.range()].starts_with('('));
        assert!(past.runnable().is_none());
    });
}

#[test]
fn too_deep_counts_lets_with_the_lets_they_use_substituted() {
    with_stack(|| {
        let mut lets = String::from("let a0 = x;\n");
        for i in 1..12_000 {
            lets.push_str(&format!("let a{i} = a{} + 1;\n", i - 1));
        }
        let text = format!(
            "machine M {{\n  states A, B;\n  input x: num;\n  transition {{\n{lets}    if (a11999 > 0) {{ return B; }}\n    return A;\n  }}\n}}\n"
        );
        let analysis = crate::analyze(&text);
        let deep = too_deep(&analysis);
        assert_eq!(deep.len(), 1, "one report, not one per later `let`");
        assert!(
            deep[0]
                .message
                .starts_with("`a10000` nests deeper than 10000 levels"),
            "{}",
            deep[0].message
        );
    });
}
