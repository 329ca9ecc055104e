; Syntax highlighting for RSM.
;
; In tree-sitter 0.27 the last pattern that matches a node wins, so the
; catch-alls come first and each later section refines them. Names used in
; expressions are resolved through locals.scm, so a reference to a param, an
; input or a state takes the highlight of its declaration.

; Catch-alls
; ----------

(identifier) @variable

; A name that looks like a state (ALL_CAPS) is a state wherever it appears,
; even before its declaration or when the declaration is missing.
((identifier) @constant
  (#match? @constant "^[A-Z][A-Z0-9_]*$"))

; Declarations
; ------------

(machine_declaration
  name: (identifier) @module)

(states_declaration
  name: (identifier) @constant)

(start_declaration
  state: (identifier) @constant)

(final_declaration
  state: (identifier) @constant)

(input_declaration
  name: (identifier) @variable)

(var_declaration
  name: (identifier) @variable)

(param_declaration
  name: (identifier) @variable.parameter)

(let_statement
  name: (identifier) @variable)

(primitive_type) @type.builtin

; Expressions
; -----------

(field_expression
  field: (identifier) @property)

; Every function of RSM is built in; any other name in a call is an error that
; core reports, and is shown as an ordinary function.
(call_expression
  function: (identifier) @function)

((call_expression
  function: (identifier) @function.builtin)
  (#any-of? @function.builtin
    "abs" "min" "max" "clamp"
    "dot" "cross" "vec2"
    "sqrt" "exp" "ln" "sin" "cos" "tan" "asin" "acos" "atan" "atan2"
    "norm" "dist" "angle_mod" "floor" "ceil"))

(current_state) @variable.builtin

(pi) @constant.builtin

(number) @number

(boolean) @boolean

; Keywords
; --------

[
  "machine"
  "states"
  "start"
  "final"
  "input"
  "var"
  "param"
  "transition"
  "let"
  "in"
] @keyword

"return" @keyword.return

[
  "if"
  "else"
] @keyword.conditional

; Operators and punctuation
; -------------------------

[
  "||"
  "&&"
  "=="
  "!="
  "<"
  "<="
  ">"
  ">="
  "+"
  "-"
  "*"
  "/"
  "!"
  "="
] @operator

[
  ","
  ";"
  ":"
  "."
] @punctuation.delimiter

[
  "("
  ")"
  "["
  "]"
  "{"
  "}"
] @punctuation.bracket

; Comments
; --------

[
  (line_comment)
  (block_comment)
] @comment

(doc_comment) @comment.documentation
