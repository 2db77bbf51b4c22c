//! Request fields bounded while they are parsed: lists, strings and free-form JSON that stop
//! at their limit instead of allocating whatever a body of `--max-body-mib` could make them.

use std::cell::Cell;
use std::fmt;
use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};

/// A list of at most `MAX` entries (the error, at the list's path, names the bound).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct BoundedVec<T, const MAX: usize>(pub Vec<T>);

impl<'de, T: Deserialize<'de>, const MAX: usize> Deserialize<'de> for BoundedVec<T, MAX> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ListVisitor<T, const MAX: usize>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>, const MAX: usize> Visitor<'de> for ListVisitor<T, MAX> {
            type Value = BoundedVec<T, MAX>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a list of at most {MAX} entries")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                // The hint is the client's word: capped, so that it cannot size an allocation.
                let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(MAX).min(1024));
                while let Some(item) = seq.next_element()? {
                    if out.len() == MAX {
                        return Err(de::Error::invalid_length(MAX + 1, &self));
                    }
                    out.push(item);
                }
                Ok(BoundedVec(out))
            }
        }
        deserializer.deserialize_seq(ListVisitor(PhantomData))
    }
}

/// A string of at most `MAX` bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct BoundedString<const MAX: usize>(pub String);

impl<'de, const MAX: usize> Deserialize<'de> for BoundedString<MAX> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct StringVisitor<const MAX: usize>;
        impl<const MAX: usize> Visitor<'_> for StringVisitor<MAX> {
            type Value = BoundedString<MAX>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a string of at most {MAX} bytes")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                if v.len() > MAX {
                    return Err(E::invalid_length(v.len(), &self));
                }
                Ok(BoundedString(v.to_owned()))
            }
        }
        deserializer.deserialize_str(StringVisitor::<MAX>)
    }
}

/// The most values (objects, lists, scalars) in a free-form JSON field.
pub(super) const MAX_JSON_VALUES: usize = 1024;
/// The deepest nesting of a free-form JSON field.
pub(super) const MAX_JSON_DEPTH: usize = 8;
/// The longest string or key in a free-form JSON field, bytes.
pub(super) const MAX_JSON_STRING_BYTES: usize = 256;

/// A JSON object of at most [`MAX_JSON_VALUES`] values, [`MAX_JSON_DEPTH`] levels and strings of
/// at most [`MAX_JSON_STRING_BYTES`] bytes (the agent configuration's overrides).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct BoundedObject(pub Map<String, Value>);

impl<'de> Deserialize<'de> for BoundedObject {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let values = Cell::new(0);
        match (BoundedValue { depth: 1, values: &values }).deserialize(deserializer)? {
            Value::Object(map) => Ok(BoundedObject(map)),
            _ => Err(de::Error::custom("expected an object")),
        }
    }
}

/// Parses one value of a bounded JSON field, counting into `values`.
struct BoundedValue<'c> {
    depth: usize,
    values: &'c Cell<usize>,
}

impl BoundedValue<'_> {
    fn count<E: de::Error>(&self) -> Result<(), E> {
        let n = self.values.get() + 1;
        self.values.set(n);
        if n > MAX_JSON_VALUES {
            return Err(E::custom(format!("more than {MAX_JSON_VALUES} values")));
        }
        Ok(())
    }

    fn nested<E: de::Error>(&self) -> Result<BoundedValue<'_>, E> {
        if self.depth >= MAX_JSON_DEPTH {
            return Err(E::custom(format!("nested deeper than {MAX_JSON_DEPTH} levels")));
        }
        Ok(BoundedValue { depth: self.depth + 1, values: self.values })
    }

    fn string<E: de::Error>(v: &str) -> Result<String, E> {
        if v.len() > MAX_JSON_STRING_BYTES {
            return Err(E::custom(format!(
                "a string of {} bytes; at most {MAX_JSON_STRING_BYTES}",
                v.len()
            )));
        }
        Ok(v.to_owned())
    }
}

impl<'de> DeserializeSeed<'de> for BoundedValue<'_> {
    type Value = Value;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for BoundedValue<'_> {
    type Value = Value;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Value, E> {
        self.count()?;
        Ok(Value::Bool(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Value, E> {
        self.count()?;
        Ok(Value::from(v))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Value, E> {
        self.count()?;
        Ok(Value::from(v))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Value, E> {
        self.count()?;
        serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| E::custom(format!("{v} is not a finite number")))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Value, E> {
        self.count()?;
        Ok(Value::String(Self::string(v)?))
    }
    fn visit_unit<E: de::Error>(self) -> Result<Value, E> {
        self.count()?;
        Ok(Value::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        self.count()?;
        let mut out = Vec::new();
        while let Some(value) = seq.next_element_seed(self.nested()?)? {
            out.push(value);
        }
        Ok(Value::Array(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        self.count()?;
        let mut out = Map::new();
        while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            let key = Self::string(&key)?;
            let value = map.next_value_seed(self.nested()?)?;
            out.insert(key, value);
        }
        Ok(Value::Object(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_stop_at_their_bound() {
        let ok: BoundedVec<u8, 3> = serde_json::from_str("[1, 2, 3]").unwrap();
        assert_eq!(ok.0, vec![1, 2, 3]);
        let err = serde_json::from_str::<BoundedVec<u8, 3>>("[1, 2, 3, 4]").unwrap_err();
        assert!(
            err.to_string().contains("invalid length 4, expected a list of at most 3 entries"),
            "{err}"
        );
    }

    #[test]
    fn strings_stop_at_their_bound() {
        let ok: BoundedString<4> = serde_json::from_str(r#""abcd""#).unwrap();
        assert_eq!(ok.0, "abcd");
        // Bytes, not characters: "é" is two.
        let err = serde_json::from_str::<BoundedString<4>>(r#""abcé""#).unwrap_err();
        assert!(err.to_string().contains("invalid length 5"), "{err}");
    }

    #[test]
    fn free_form_objects_are_bounded_in_values_depth_and_strings() {
        let ok: BoundedObject =
            serde_json::from_str(r#"{"a": 1, "b": {"c": [true, null, 1.5, "x"]}}"#).unwrap();
        assert_eq!(
            Value::Object(ok.0),
            serde_json::json!({"a": 1, "b": {"c": [true, null, 1.5, "x"]}})
        );
        let wide = format!("{{\"a\": [{}]}}", vec!["0"; MAX_JSON_VALUES].join(","));
        let err = serde_json::from_str::<BoundedObject>(&wide).unwrap_err();
        assert!(err.to_string().contains("more than 1024 values"), "{err}");
        let deep =
            format!("{{\"a\": {}{}}}", "[".repeat(MAX_JSON_DEPTH), "]".repeat(MAX_JSON_DEPTH));
        let err = serde_json::from_str::<BoundedObject>(&deep).unwrap_err();
        assert!(err.to_string().contains("nested deeper than 8"), "{err}");
        let long = format!("{{\"a\": \"{}\"}}", "x".repeat(MAX_JSON_STRING_BYTES + 1));
        assert!(serde_json::from_str::<BoundedObject>(&long).is_err());
        assert!(serde_json::from_str::<BoundedObject>("[1]").is_err());
    }
}
