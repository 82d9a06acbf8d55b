//! JSON values of unit parameters, as a telemetry stream announces them (a leaf module).

use serde_json::{Map, Value};

/// A JSON number, `null` if it is not finite (as the stream format writes them).
pub fn number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// The parameters of a unit as a JSON object (name -> value).
pub type ParamMap = Map<String, Value>;
