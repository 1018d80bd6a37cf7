//! A diagonal gain matrix as a config file gives it: `g·I` (one number) or `diag(g₁ … gₘ)`
//! (a list). One type for the controller's `K_P`, `K_D`, `M_d`, `B_d`, `K_d`, the CLIK gains
//! and the observer's `K_O`.

use nalgebra::DVector;
use serde::de::{self, Deserialize, Deserializer, SeqAccess, Visitor};

/// `kp = 100` (every axis) or `kp = [100, 100, 50]` (per axis).
///
/// Anything else is refused naming what a gain is and what it got:
///
/// ```
/// use nullspace::gain::Gain;
/// #[derive(serde::Deserialize)]
/// struct T { kp: Gain }
/// let t: T = toml::from_str("kp = [1, 2.5]").unwrap();
/// assert_eq!(t.kp, Gain::Diagonal(vec![1.0, 2.5]));
/// let e = toml::from_str::<T>("kp = \"abc\"").err().unwrap().to_string();
/// assert!(e.contains("expected a number or one per axis or joint, got \"abc\""), "{e}");
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum Gain {
    /// `g·I`.
    Scalar(f64),
    /// `diag(g)`.
    Diagonal(Vec<f64>),
}

/// What a gain is, for the errors of [`Gain`]'s deserialisation.
const EXPECTED: &str = "a number or one per axis or joint";

struct GainVisitor;

impl<'de> Visitor<'de> for GainVisitor {
    type Value = Gain;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(EXPECTED)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Gain, E> {
        Ok(Gain::Scalar(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Gain, E> {
        Ok(Gain::Scalar(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Gain, E> {
        Ok(Gain::Scalar(v as f64))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Gain, E> {
        Err(E::custom(format!("expected {EXPECTED}, got \"{v}\"")))
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Gain, E> {
        Err(E::custom(format!("expected {EXPECTED}, got {v}")))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Gain, A::Error> {
        let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0));
        while let Some(v) = seq.next_element::<Number>()? {
            out.push(v.0);
        }
        Ok(Gain::Diagonal(out))
    }
}

impl<'de> Deserialize<'de> for Gain {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(GainVisitor)
    }
}

/// One entry of a per-axis gain: a number (an integer is taken as one).
struct Number(f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Number;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Number, E> {
                Ok(Number(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Number, E> {
                Err(E::custom(format!("expected a number, got \"{v}\"")))
            }
        }
        d.deserialize_any(V)
    }
}

impl From<f64> for Gain {
    fn from(g: f64) -> Self {
        Gain::Scalar(g)
    }
}

impl From<Vec<f64>> for Gain {
    fn from(g: Vec<f64>) -> Self {
        Gain::Diagonal(g)
    }
}

impl<const N: usize> From<[f64; N]> for Gain {
    fn from(g: [f64; N]) -> Self {
        Gain::Diagonal(g.to_vec())
    }
}

/// What every entry of a gain must satisfy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainSign {
    /// `> 0`.
    Positive,
    /// `≥ 0`.
    NonNegative,
    /// Any finite value (a bias, an offset).
    Any,
}

/// Why a gain was refused; `index` is the entry of a list (`None` for one number).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GainError {
    #[error("expected {expected} values, got {got}")]
    Length { expected: usize, got: usize },
    #[error("must be finite, got {value}")]
    NotFinite { index: Option<usize>, value: f64 },
    #[error("must be positive, got {value}")]
    NotPositive { index: Option<usize>, value: f64 },
    #[error("must not be negative, got {value}")]
    Negative { index: Option<usize>, value: f64 },
}

impl GainError {
    /// The path of the offending value below the gain's own `field`: `field[i]` for an entry
    /// of a list, `field` otherwise.
    pub fn field(&self, field: &str) -> String {
        match self.index() {
            Some(i) => format!("{field}[{i}]"),
            None => field.to_string(),
        }
    }

    /// The entry the error is about, if the gain is a list.
    pub fn index(&self) -> Option<usize> {
        match self {
            GainError::Length { .. } => None,
            GainError::NotFinite { index, .. }
            | GainError::NotPositive { index, .. }
            | GainError::Negative { index, .. } => *index,
        }
    }
}

/// A gain refused at the configuration path `field` (`kp[2]` for an entry of a list): one
/// error type for every configuration that holds gains (the CLIK, the observer, the
/// sensors).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {error}")]
pub struct FieldGainError {
    /// The path of the offending value.
    pub field: String,
    /// What is wrong with it.
    pub error: GainError,
}

impl Gain {
    /// [`Gain::diagonal`], its error naming the gain's configuration path `field`.
    ///
    /// ```
    /// use nullspace::gain::{Gain, GainSign};
    /// let e = Gain::Diagonal(vec![1.0, -1.0]).diagonal_at("ns.kn", 2, GainSign::NonNegative);
    /// assert_eq!(e.unwrap_err().to_string(), "ns.kn[1]: must not be negative, got -1");
    /// ```
    pub fn diagonal_at(
        &self,
        field: &str,
        n: usize,
        sign: GainSign,
    ) -> Result<DVector<f64>, FieldGainError> {
        self.diagonal(n, sign).map_err(|error| FieldGainError {
            field: error.field(field),
            error,
        })
    }

    /// The diagonal as `n` validated entries.
    pub fn diagonal(&self, n: usize, sign: GainSign) -> Result<DVector<f64>, GainError> {
        let mut d = DVector::zeros(n);
        self.fill_diagonal(&mut d, sign)?;
        Ok(d)
    }

    /// The diagonal validated into `out` (its length is the gain's), allocating nothing:
    /// what a running controller uses to change a gain.
    ///
    /// ```
    /// use nalgebra::DVector;
    /// use nullspace::gain::{Gain, GainSign};
    /// let mut d = DVector::zeros(3);
    /// Gain::Scalar(2.0).fill_diagonal(&mut d, GainSign::Positive).unwrap();
    /// assert_eq!(d.as_slice(), &[2.0, 2.0, 2.0]);
    /// assert!(Gain::Diagonal(vec![1.0]).fill_diagonal(&mut d, GainSign::Any).is_err());
    /// ```
    pub fn fill_diagonal(&self, out: &mut DVector<f64>, sign: GainSign) -> Result<(), GainError> {
        let check = |index: Option<usize>, value: f64| {
            if !value.is_finite() {
                Err(GainError::NotFinite { index, value })
            } else if sign == GainSign::Positive && value <= 0.0 {
                Err(GainError::NotPositive { index, value })
            } else if sign == GainSign::NonNegative && value < 0.0 {
                Err(GainError::Negative { index, value })
            } else {
                Ok(value)
            }
        };
        match self {
            Gain::Scalar(v) => out.fill(check(None, *v)?),
            Gain::Diagonal(values) if values.len() != out.len() => {
                return Err(GainError::Length {
                    expected: out.len(),
                    got: values.len(),
                })
            }
            Gain::Diagonal(values) => {
                for (i, v) in values.iter().enumerate() {
                    out[i] = check(Some(i), *v)?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_and_list_validate_every_entry() {
        let n = GainSign::NonNegative;
        assert_eq!(
            Gain::Scalar(2.0).diagonal(3, n).unwrap().as_slice(),
            &[2.0; 3]
        );
        assert_eq!(
            Gain::Diagonal(vec![1.0, 0.0])
                .diagonal(2, n)
                .unwrap()
                .as_slice(),
            &[1.0, 0.0]
        );
        assert_eq!(
            Gain::Diagonal(vec![1.0]).diagonal(2, n),
            Err(GainError::Length {
                expected: 2,
                got: 1
            })
        );
        let e = Gain::Diagonal(vec![1.0, 0.0])
            .diagonal(2, GainSign::Positive)
            .unwrap_err();
        assert_eq!(e.index(), Some(1));
        assert_eq!(e.field("kp"), "kp[1]");
        assert!(matches!(
            Gain::Scalar(-1.0).diagonal(1, n),
            Err(GainError::Negative { .. })
        ));
        assert!(matches!(
            Gain::Scalar(f64::NAN).diagonal(1, n),
            Err(GainError::NotFinite { .. })
        ));
        let any = GainSign::Any;
        assert_eq!(Gain::Scalar(-1.0).diagonal(1, any).unwrap()[0], -1.0);
        assert!(matches!(
            Gain::Scalar(f64::INFINITY).diagonal(1, any),
            Err(GainError::NotFinite { .. })
        ));
    }
}
