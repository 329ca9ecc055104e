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
    ($($variant:ident = $name:literal ($($arg:ident: $ty:ident),*) -> $ret:ident, $class:ident, $doc:literal;)*) => {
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
                    $(Builtin::$variant => &[$(Type::$ty),*],)*
                }
            }

            /// The parameters' names, as signature help shows them.
            pub fn param_names(self) -> &'static [&'static str] {
                match self {
                    $(Builtin::$variant => &[$(stringify!($arg)),*],)*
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

            /// What it computes, in one line.
            pub fn doc(self) -> &'static str {
                match self {
                    $(Builtin::$variant => $doc,)*
                }
            }
        }
    };
}

builtins! {
    Abs = "abs"(x: Num) -> Num, PiecewiseLinear, "The absolute value of `x`.";
    Min = "min"(x: Num, y: Num) -> Num, PiecewiseLinear, "The smaller of `x` and `y`.";
    Max = "max"(x: Num, y: Num) -> Num, PiecewiseLinear, "The larger of `x` and `y`.";
    Clamp = "clamp"(x: Num, lo: Num, hi: Num) -> Num, PiecewiseLinear, "`x` limited to `[lo, hi]`.";
    Dot = "dot"(a: Vec2, b: Vec2) -> Num, Polynomial, "The dot product of `a` and `b`.";
    Cross = "cross"(a: Vec2, b: Vec2) -> Num, Polynomial, "The z of the 3-D cross product of `a` and `b`: `a.x * b.y - a.y * b.x`.";
    Vec2 = "vec2"(x: Num, y: Num) -> Vec2, Polynomial, "The vector `(x, y)`.";
    Sqrt = "sqrt"(x: Num) -> Num, Transcendental, "The square root of `x` (an error below 0).";
    Exp = "exp"(x: Num) -> Num, Transcendental, "e to the power `x`.";
    Ln = "ln"(x: Num) -> Num, Transcendental, "The natural logarithm of `x` (an error at or below 0).";
    Sin = "sin"(x: Num) -> Num, Transcendental, "The sine of `x` radians.";
    Cos = "cos"(x: Num) -> Num, Transcendental, "The cosine of `x` radians.";
    Tan = "tan"(x: Num) -> Num, Transcendental, "The tangent of `x` radians.";
    Asin = "asin"(x: Num) -> Num, Transcendental, "The arcsine of `x`, in [-pi/2, pi/2] (an error outside [-1, 1]).";
    Acos = "acos"(x: Num) -> Num, Transcendental, "The arccosine of `x`, in [0, pi] (an error outside [-1, 1]).";
    Atan = "atan"(x: Num) -> Num, Transcendental, "The arctangent of `x`, in (-pi/2, pi/2).";
    Atan2 = "atan2"(y: Num, x: Num) -> Num, Transcendental, "The angle of the point `(x, y)`, in (-pi, pi].";
    Norm = "norm"(v: Vec2) -> Num, Transcendental, "The length of `v`.";
    Dist = "dist"(a: Vec2, b: Vec2) -> Num, Transcendental, "The distance between `a` and `b`: `norm(a - b)`.";
    AngleMod = "angle_mod"(a: Num) -> Num, Transcendental, "The angle `a` mapped to (-pi, pi].";
    Floor = "floor"(x: Num) -> Num, Transcendental, "The largest integer not above `x`.";
    Ceil = "ceil"(x: Num) -> Num, Transcendental, "The smallest integer not below `x`.";
}

impl Builtin {
    /// Whether it gives a number for every operand of its types, with no
    /// domain to check (`sin`, `dist`; not `sqrt`, `clamp` or `vec2`).
    pub fn is_plain(self) -> bool {
        !matches!(
            self,
            Builtin::Clamp
                | Builtin::Vec2
                | Builtin::Sqrt
                | Builtin::Ln
                | Builtin::Asin
                | Builtin::Acos
        )
    }

    pub fn from_name(name: &str) -> Option<Builtin> {
        Builtin::ALL
            .iter()
            .copied()
            .find(|builtin| builtin.name() == name)
    }

    /// The signature with the parameters' names:
    /// `clamp(x: num, lo: num, hi: num) -> num`.
    pub fn labelled_signature(self) -> String {
        let params: Vec<String> = self
            .param_names()
            .iter()
            .zip(self.params())
            .map(|(name, ty)| format!("{name}: {}", ty.name()))
            .collect();
        format!(
            "{}({}) -> {}",
            self.name(),
            params.join(", "),
            self.returns().name()
        )
    }

    /// What it does to the parameters that flow into it (SPEC §2), for a
    /// reader.
    pub fn class_note(self) -> &'static str {
        match self.class() {
            FunctionClass::PiecewiseLinear => {
                "Piecewise-linear: the parameters in its arguments stay repairable."
            }
            FunctionClass::Polynomial => {
                "Polynomial: the parameters in its arguments stay repairable."
            }
            FunctionClass::Transcendental => {
                "Transcendental: a parameter in its arguments becomes unrepairable."
            }
        }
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
