//! `[codegen]` of `srtr.toml` (SPEC §9): the files a project generates
//! from its machine, which `srtr repair --write` regenerates and `srtr
//! check` compares with what `srtr codegen` would write now.

use std::path::PathBuf;

use super::{Reader, Value, in_source_order};
use crate::codegen::Lang;
use crate::span::Span;

/// One generated file of `[codegen]`.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedFile {
    pub lang: Lang,
    /// Resolved against the project's directory.
    pub path: PathBuf,
    /// The value that names it.
    pub span: Span,
}

pub(crate) const CODEGEN_KEYS: [&str; 2] = ["cpp", "python"];

impl Reader<'_> {
    /// `[codegen]`: `cpp = "…"` and `python = "…"`, each optional.
    pub(super) fn codegen(
        &self,
        value: &Value<'_>,
    ) -> Result<Vec<GeneratedFile>, super::ProjectError> {
        let table = self.table(value, "`codegen`")?;
        let mut files = Vec::new();
        for (key, entry) in in_source_order(table) {
            let lang = match key.get_ref().as_ref() {
                "cpp" => Lang::Cpp,
                "python" => Lang::Python,
                _ => {
                    self.unknown_key(key, Some("`[codegen]`"), &CODEGEN_KEYS);
                    continue;
                }
            };
            let what = format!("`{}` of `[codegen]`", key.get_ref());
            let text = self.non_empty_string(entry, &what, "the path of the generated file")?;
            files.push(GeneratedFile {
                lang,
                path: self.directory.join(text),
                span: Span::from(entry.span()),
            });
        }
        Ok(files)
    }
}
