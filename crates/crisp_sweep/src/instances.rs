//! Instance ranges by name: `train`, `test`, `val` or `A..B` ([`crisp_env::Split`]).

use std::ops::Range;

use crisp_env::Split;

/// `train` (0..100), `test` (100..200), `val` or `validation` (200..300), or a range `A..B`
/// (end excluded) as a range of instances.
pub fn parse_instances(text: &str) -> Result<Range<u64>, String> {
    match text.trim() {
        "train" => return Ok(Split::Train.range()),
        "test" => return Ok(Split::Test.range()),
        "val" | "validation" => return Ok(Split::Validation.range()),
        _ => {}
    }
    let (a, b) = text.split_once("..").ok_or_else(|| format!("instances {text:?}: expected train, test, val or A..B, e.g. 100..200"))?;
    let a: u64 = a.trim().parse().map_err(|_| format!("instances {text:?}: bad start"))?;
    let b: u64 = b.trim().parse().map_err(|_| format!("instances {text:?}: bad end"))?;
    if b <= a {
        return Err(format!("instances {text:?}: the range is empty"));
    }
    Ok(a..b)
}

/// The split a range lies in (`train`, `test`, `validation`), or `mixed splits`.
pub fn split_name(range: &Range<u64>) -> String {
    Split::ALL.iter().find(|s| s.range().start <= range.start && range.end <= s.range().end).map_or("mixed splits".to_owned(), |s| format!("{s:?}").to_lowercase())
}
