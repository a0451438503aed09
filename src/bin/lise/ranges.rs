//! The valid range of every numeric flag, checked when the command line is
//! parsed: a value outside it is refused before any file is read, with the
//! range in the message (and in each flag's help).

use std::fmt::Display;
use std::str::FromStr;

/// A clap value parser of a number within `lo..=hi` (NaN and infinities
/// are outside every range).
pub fn within<T>(lo: T, hi: T) -> impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static
where
    T: FromStr + PartialOrd + Display + Copy + Send + Sync + 'static,
    T::Err: Display,
{
    move |s: &str| {
        let value: T = s.trim().parse().map_err(|e| format!("`{s}` is not a number ({e})"))?;
        // `contains` is false for NaN, and the bounds are finite.
        if (lo..=hi).contains(&value) { Ok(value) } else { Err(format!("{} is outside {lo}–{hi}", s.trim())) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_what_lies_outside_and_what_is_no_number() {
        let mm = within(1.0, 10_000.0);
        assert_eq!(mm("94"), Ok(94.0));
        assert_eq!(mm("1e308").unwrap_err(), "1e308 is outside 1–10000");
        assert!(mm("NaN").unwrap_err().contains("outside"));
        assert!(mm("inf").unwrap_err().contains("outside"));
        assert!(mm("ninety").unwrap_err().contains("not a number"));
        let px = within(32u32, 1024);
        assert_eq!(px("128"), Ok(128));
        assert_eq!(px("100000").unwrap_err(), "100000 is outside 32–1024");
        assert!(px("-1").unwrap_err().contains("not a number"));
    }
}
