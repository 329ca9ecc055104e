//! The types of RSM values.

use std::fmt;

use crate::syntax::ast::TypeName;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Type {
    /// A real number, f64 at run time.
    Num,
    Bool,
    /// A 2-vector of reals.
    Vec2,
    /// One of the machine's states.
    State,
    /// The type of an expression whose error is already reported; it is
    /// compatible with everything, so one mistake gives one diagnostic.
    Error,
}

impl Type {
    pub fn name(self) -> &'static str {
        match self {
            Type::Num => "num",
            Type::Bool => "bool",
            Type::Vec2 => "vec2",
            Type::State => "state",
            Type::Error => "{unknown}",
        }
    }

    /// Whether a value of type `self` may stand where `expected` is required.
    pub fn fits(self, expected: Type) -> bool {
        self == expected || self == Type::Error || expected == Type::Error
    }
}

impl From<TypeName> for Type {
    fn from(name: TypeName) -> Type {
        match name {
            TypeName::Num => Type::Num,
            TypeName::Bool => Type::Bool,
            TypeName::Vec2 => Type::Vec2,
        }
    }
}

impl fmt::Display for Type {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
