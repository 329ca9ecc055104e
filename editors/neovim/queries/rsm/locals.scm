; Scopes, definitions and references for RSM.
;
; The machine body holds the declarations, which are visible everywhere in
; it; each block holds the `let`s declared in it and its nested blocks.

; Scopes
; ------

(machine_body) @local.scope

(block) @local.scope

; Definitions
; -----------

(states_declaration
  name: (identifier) @local.definition)

(input_declaration
  name: (identifier) @local.definition)

(var_declaration
  name: (identifier) @local.definition)

(param_declaration
  name: (identifier) @local.definition)

(let_statement
  name: (identifier) @local.definition)

; References
; ----------

; Only identifiers in the position of an expression, and the states named by
; `start` and `final`, are references: the field after `.` and the name of a
; called function are not, and must keep their own highlights even when a
; declaration of the same name exists.

(start_declaration
  state: (identifier) @local.reference)

(final_declaration
  state: (identifier) @local.reference)

(param_declaration
  value: (identifier) @local.reference)

(bounds
  lo: (identifier) @local.reference)

(bounds
  hi: (identifier) @local.reference)

(let_statement
  value: (identifier) @local.reference)

(if_statement
  condition: (identifier) @local.reference)

(return_statement
  value: (identifier) @local.reference)

(binary_expression
  left: (identifier) @local.reference)

(binary_expression
  right: (identifier) @local.reference)

(unary_expression
  operand: (identifier) @local.reference)

(field_expression
  value: (identifier) @local.reference)

(arguments
  argument: (identifier) @local.reference)

(parenthesized_expression
  expression: (identifier) @local.reference)
