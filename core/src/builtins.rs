//! The built-in functions of RSM: names, signatures, and their class, which
//! decides what they do to repairability (SPEC §1, §2).
//!
//! Their concrete meaning lives in [`crate::eval`]; this module is only the
//! table that every stage agrees on.

use crate::types::Type;

/// What a function does to the parameters that flow into it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FunctionClass {
    /// `abs`, `min`, `max`, `clamp`: exact in linear arithmetic with case splits.
    PiecewiseLinear,
    /// `dot`, `cross`, `vec2`, `.x`, `.y`: sums and products.
    Polynomial,
    /// Everything an SMT solver cannot reason about exactly.
    Transcendental,
}

macro_rules! builtins {
    ($($variant:ident = $name:literal ($($arg:ident),*) -> $ret:ident, $class:ident;)*) => {
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Builtin {
            $($variant,)*
        }

        impl Builtin {
            pub const ALL: &'static [Builtin] = &[$(Builtin::$variant,)*];

            pub fn name(self) -> &'static str {
                match self {
                    $(Builtin::$variant => $name,)*
                }
            }

            pub fn params(self) -> &'static [Type] {
                match self {
                    $(Builtin::$variant => &[$(Type::$arg),*],)*
                }
            }

            pub fn returns(self) -> Type {
                match self {
                    $(Builtin::$variant => Type::$ret,)*
                }
            }

            pub fn class(self) -> FunctionClass {
                match self {
                    $(Builtin::$variant => FunctionClass::$class,)*
                }
            }
        }
    };
}

builtins! {
    Abs = "abs"(Num) -> Num, PiecewiseLinear;
    Min = "min"(Num, Num) -> Num, PiecewiseLinear;
    Max = "max"(Num, Num) -> Num, PiecewiseLinear;
    Clamp = "clamp"(Num, Num, Num) -> Num, PiecewiseLinear;
    Dot = "dot"(Vec2, Vec2) -> Num, Polynomial;
    Cross = "cross"(Vec2, Vec2) -> Num, Polynomial;
    Vec2 = "vec2"(Num, Num) -> Vec2, Polynomial;
    Sqrt = "sqrt"(Num) -> Num, Transcendental;
    Exp = "exp"(Num) -> Num, Transcendental;
    Ln = "ln"(Num) -> Num, Transcendental;
    Sin = "sin"(Num) -> Num, Transcendental;
    Cos = "cos"(Num) -> Num, Transcendental;
    Tan = "tan"(Num) -> Num, Transcendental;
    Asin = "asin"(Num) -> Num, Transcendental;
    Acos = "acos"(Num) -> Num, Transcendental;
    Atan = "atan"(Num) -> Num, Transcendental;
    Atan2 = "atan2"(Num, Num) -> Num, Transcendental;
    Norm = "norm"(Vec2) -> Num, Transcendental;
    Dist = "dist"(Vec2, Vec2) -> Num, Transcendental;
    AngleMod = "angle_mod"(Num) -> Num, Transcendental;
    Floor = "floor"(Num) -> Num, Transcendental;
    Ceil = "ceil"(Num) -> Num, Transcendental;
}

impl Builtin {
    pub fn from_name(name: &str) -> Option<Builtin> {
        Builtin::ALL
            .iter()
            .copied()
            .find(|builtin| builtin.name() == name)
    }

    /// The signature as a user reads it: `clamp(num, num, num) -> num`.
    pub fn signature(self) -> String {
        let params: Vec<&str> = self.params().iter().map(|ty| ty.name()).collect();
        format!(
            "{}({}) -> {}",
            self.name(),
            params.join(", "),
            self.returns().name()
        )
    }
}
