//! Pairs of numbers in files, read exactly.

/// A pair of numbers in a file (`[t, value]`, a window, a band): exactly two, so that a third
/// is refused rather than dropped (serde's fixed-size arrays ignore extra elements).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Two(pub [f64; 2]);

impl<'de> serde::Deserialize<'de> for Two {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Two, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Two;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an array of exactly two numbers")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Two, A::Error> {
                use serde::de::Error;
                let x: f64 = a
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(0, &self))?;
                let y: f64 = a
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(1, &self))?;
                let mut n = 2;
                while a.next_element::<serde::de::IgnoredAny>()?.is_some() {
                    n += 1;
                }
                if n > 2 {
                    return Err(A::Error::invalid_length(n, &self));
                }
                Ok(Two([x, y]))
            }
        }
        d.deserialize_seq(V)
    }
}

/// `deserialize_with` for a list of [`Two`]s kept as arrays.
pub(crate) fn exact_pairs<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Vec<[f64; 2]>, D::Error> {
    let v: Vec<Two> = serde::Deserialize::deserialize(d)?;
    Ok(v.into_iter().map(|t| t.0).collect())
}
