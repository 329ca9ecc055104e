//! `srtr codegen PATH --lang cpp|python [-o FILE]`: the transition function
//! as code the robot runs (SPEC §9), on stdout or written atomically.

use std::io::Write;
use std::path::Path;

use clap::ValueEnum;
use srtr_core::codegen::{self, Lang};
use srtr_core::session::Opened;

use crate::{ColorMode, Outcome, load};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CodegenLang {
    /// One C++17 header, standard library only.
    Cpp,
    /// One Python 3.9+ module, standard library only.
    Python,
}

impl From<CodegenLang> for Lang {
    fn from(lang: CodegenLang) -> Lang {
        match lang {
            CodegenLang::Cpp => Lang::Cpp,
            CodegenLang::Python => Lang::Python,
        }
    }
}

pub fn run(path: &Path, lang: CodegenLang, output: Option<&Path>, color: ColorMode) -> Outcome {
    let opened = match load::open(path, &[], &[]) {
        Ok(opened) => opened,
        Err(error) => return load::report(&error, color),
    };
    let code = match generate(&opened, lang.into()) {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {}: {message}", load::shown(&opened.machine_path));
            return Outcome::Findings;
        }
    };
    match output {
        Some(file) => match srtr_core::edit::write_atomic(file, code.as_bytes()) {
            Ok(()) => Outcome::Clean,
            Err(error) => {
                eprintln!(
                    "error: {}: cannot write the code: {error}",
                    load::shown(file)
                );
                Outcome::Failed
            }
        },
        None => {
            let mut out = std::io::stdout().lock();
            match out.write_all(code.as_bytes()).and_then(|()| out.flush()) {
                Ok(()) => Outcome::Clean,
                Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Outcome::Clean,
                Err(error) => {
                    eprintln!("error: cannot write the code: {error}");
                    Outcome::Failed
                }
            }
        }
    }
}

/// The code for the opened machine, as every front door generates it
/// ([`codegen::Source::of`]).
fn generate(opened: &Opened, lang: Lang) -> Result<String, String> {
    let machine = opened.machine().map_err(|e| e.to_string())?;
    let file = codegen::file_name(&opened.machine_path);
    let source = codegen::Source::of(&file, &opened.source, opened.session.project());
    codegen::generate(lang, machine, &source).map_err(|e| e.to_string())
}
