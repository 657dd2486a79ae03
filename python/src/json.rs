//! The library's report types as Python objects: serialised to JSON text with serde_json, then read with Python's
//! `json.loads`. The objects are exactly the CLI's (the same keys in the same order, the same numbers: both sides
//! print and read floats by their shortest round-trip form), with no conversion code to keep in step with the types.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;

static LOADS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// The JSON text `text` as Python objects (dicts, lists, str, int, float, bool, None).
pub fn loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    let loads = LOADS.get_or_try_init(py, || py.import("json")?.getattr("loads").map(Bound::unbind))?;
    loads.bind(py).call1((text,))
}

/// `value` serialised as the CLI prints it (compact JSON).
pub fn text<T: serde::Serialize + ?Sized>(value: &T) -> String {
    // The report types are plain data (maps with string keys, finite or null numbers): serialising cannot fail.
    serde_json::to_string(value).expect("a report serialises to JSON")
}
