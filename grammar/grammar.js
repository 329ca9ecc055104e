/**
 * @file Tree-sitter grammar for RSM, the robot state machine language of srtr
 * @license MIT
 */

/// <reference types="tree-sitter-cli/dsl" />
// @ts-check

// Loosest first, as SPEC §1 lists them.
const PREC = {
  or: 1,
  and: 2,
  equality: 3,
  comparison: 4,
  additive: 5,
  multiplicative: 6,
  unary: 7,
  field: 8,
  call: 9,
};

module.exports = grammar({
  name: 'rsm',

  extras: $ => [/\s/, $.line_comment, $.block_comment, $.doc_comment],

  word: $ => $.identifier,

  // No conflicts: every construct is decided by its first token, and the
  // expression grammar is disambiguated by PREC alone.
  conflicts: _ => [],

  rules: {
    // A file holds one machine; core reports a missing or second one, so the
    // grammar accepts any number and keeps recovering.
    source_file: $ => repeat($.machine_declaration),

    // ---------------------------------------------------------------------
    // Declarations
    // ---------------------------------------------------------------------

    machine_declaration: $ => seq(
      'machine',
      field('name', $.identifier),
      field('body', $.machine_body),
    ),

    machine_body: $ => seq('{', repeat($._declaration), '}'),

    _declaration: $ => choice(
      $.states_declaration,
      $.start_declaration,
      $.final_declaration,
      $.input_declaration,
      $.var_declaration,
      $.param_declaration,
      $.transition_declaration,
    ),

    states_declaration: $ => seq('states', commaSep1(field('name', $.identifier)), ';'),

    start_declaration: $ => seq('start', field('state', $.identifier), ';'),

    final_declaration: $ => seq('final', commaSep1(field('state', $.identifier)), ';'),

    input_declaration: $ => seq(
      'input',
      field('name', $.identifier),
      ':',
      field('type', $.primitive_type),
      ';',
    ),

    var_declaration: $ => seq(
      'var',
      field('name', $.identifier),
      ':',
      field('type', $.primitive_type),
      ';',
    ),

    param_declaration: $ => seq(
      'param',
      field('name', $.identifier),
      optional(seq(':', field('type', $.primitive_type))),
      '=',
      field('value', $._expression),
      optional(field('bounds', $.bounds)),
      ';',
    ),

    bounds: $ => seq(
      'in',
      '[',
      field('lo', $._expression),
      ',',
      field('hi', $._expression),
      ']',
    ),

    transition_declaration: $ => seq('transition', field('body', $.block)),

    primitive_type: _ => choice('num', 'bool', 'vec2'),

    // ---------------------------------------------------------------------
    // Statements
    // ---------------------------------------------------------------------

    block: $ => seq('{', repeat($._statement), '}'),

    _statement: $ => choice(
      $.let_statement,
      $.if_statement,
      $.return_statement,
    ),

    let_statement: $ => seq(
      'let',
      field('name', $.identifier),
      '=',
      field('value', $._expression),
      ';',
    ),

    if_statement: $ => seq(
      'if',
      '(',
      field('condition', $._expression),
      ')',
      field('consequence', $.block),
      optional(field('alternative', $.else_clause)),
    ),

    else_clause: $ => seq('else', choice($.if_statement, $.block)),

    // The returned value is an expression so that `return maxDist;` parses
    // and the type checker can say it is not a state.
    return_statement: $ => seq('return', field('value', $._expression), ';'),

    // ---------------------------------------------------------------------
    // Expressions
    // ---------------------------------------------------------------------

    _expression: $ => choice(
      $.binary_expression,
      $.unary_expression,
      $.field_expression,
      $.call_expression,
      $.parenthesized_expression,
      $.identifier,
      $.number,
      $.boolean,
      $.pi,
      $.current_state,
    ),

    binary_expression: $ => {
      const table = [
        [PREC.or, '||'],
        [PREC.and, '&&'],
        [PREC.equality, choice('==', '!=')],
        // Chained comparisons parse left-associatively; core rejects them
        // with a dedicated message instead of a confusing type error.
        [PREC.comparison, choice('<', '<=', '>', '>=')],
        [PREC.additive, choice('+', '-')],
        [PREC.multiplicative, choice('*', '/')],
      ];
      return choice(...table.map(([precedence, operator]) => prec.left(
        /** @type {number} */ (precedence),
        seq(
          field('left', $._expression),
          // @ts-ignore
          field('operator', operator),
          field('right', $._expression),
        ),
      )));
    },

    unary_expression: $ => prec(PREC.unary, seq(
      field('operator', choice('-', '!')),
      field('operand', $._expression),
    )),

    field_expression: $ => prec(PREC.field, seq(
      field('value', $._expression),
      '.',
      field('field', $.identifier),
    )),

    call_expression: $ => prec(PREC.call, seq(
      field('function', $.identifier),
      field('arguments', $.arguments),
    )),

    arguments: $ => seq('(', commaSep(field('argument', $._expression)), ')'),

    parenthesized_expression: $ => seq('(', field('expression', $._expression), ')'),

    boolean: _ => choice('true', 'false'),

    pi: _ => 'pi',

    current_state: _ => 'state',

    // ---------------------------------------------------------------------
    // Tokens
    // ---------------------------------------------------------------------

    identifier: _ => /[A-Za-z_][A-Za-z0-9_]*/,

    number: _ => token(choice(
      /\d+(\.\d+)?([eE][+-]?\d+)?/,
      /\.\d+([eE][+-]?\d+)?/,
    )),

    // `///` starts a doc comment; `////` is an ordinary comment, as in Rust.
    // The two tokens match disjoint texts (exactly three slashes, or two or
    // four and more), so neither needs a lexical precedence: with one, the
    // lexer would stop at the completed `///` of a `////` line and never
    // reach the longer line comment.
    doc_comment: _ => token(seq('///', optional(seq(/[^\/\n]/, /[^\n]*/)))),

    line_comment: _ => token(choice(
      seq('//', optional(seq(/[^\/\n]/, /[^\n]*/))),
      seq('////', /[^\n]*/),
    )),

    block_comment: _ => token(seq('/*', /[^*]*\*+([^/*][^*]*\*+)*/, '/')),
  },
});

/**
 * One or more `rule`s separated by commas.
 * @param {RuleOrLiteral} rule
 * @returns {SeqRule}
 */
function commaSep1(rule) {
  return seq(rule, repeat(seq(',', rule)));
}

/**
 * Zero or more `rule`s separated by commas.
 * @param {RuleOrLiteral} rule
 * @returns {ChoiceRule}
 */
function commaSep(rule) {
  return optional(commaSep1(rule));
}
