; Symbol tags for RSM (`tree-sitter tags`, code navigation, editor outlines).
;
; Kinds: the machine is a module; its states are constants (the values of the
; machine's state type); parameters keep their own kind because they are what
; srtr repairs; inputs and program variables are fields of one trace element.
; A `///` doc comment right above a declaration becomes its documentation.

(
  (doc_comment)* @doc
  .
  (machine_declaration
    name: (identifier) @name) @definition.module
  (#strip! @doc "^///\\s?")
  (#select-adjacent! @doc @definition.module)
)

(
  (doc_comment)* @doc
  .
  (states_declaration
    name: (identifier) @name) @definition.constant
  (#strip! @doc "^///\\s?")
  (#select-adjacent! @doc @definition.constant)
)

(
  (doc_comment)* @doc
  .
  (param_declaration
    name: (identifier) @name) @definition.parameter
  (#strip! @doc "^///\\s?")
  (#select-adjacent! @doc @definition.parameter)
)

(
  (doc_comment)* @doc
  .
  [
    (input_declaration
      name: (identifier) @name)
    (var_declaration
      name: (identifier) @name)
  ] @definition.field
  (#strip! @doc "^///\\s?")
  (#select-adjacent! @doc @definition.field)
)

(call_expression
  function: (identifier) @name) @reference.call
