//! Numbers for messages and terminal text: [`Num`] (bounded: `-1e308`, never 309 digits) and [`thousands`]
//! (`1,793`). A foundation: names nothing of the crate.

/// A number for messages: plain when of ordinary size, scientific (`{:e}`) when very large or very small, so
/// that −1e308 prints as `-1e308` and not as 309 digits. `Num(x).to_string()`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        let a = v.abs();
        if v.is_finite() && a != 0.0 && !(1e-6..1e15).contains(&a) { write!(f, "{v:e}") } else { write!(f, "{v}") }
    }
}

/// `1793` → `1,793`.
pub fn thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// `n` and the noun, singular for one: `plural(1, "cluster")` → `1 cluster`, `plural(3, "cluster")` →
/// `3 clusters` (nouns that take `s`; the number grouped as by [`thousands`]).
pub fn plural(n: usize, noun: &str) -> String {
    if n == 1 { format!("1 {noun}") } else { format!("{} {noun}s", thousands(n)) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_is_singular() {
        assert_eq!(
            (plural(1, "cluster"), plural(0, "event"), plural(1200, "trip")),
            ("1 cluster".to_string(), "0 events".to_string(), "1,200 trips".to_string())
        );
    }

    #[test]
    fn numbers_are_bounded_and_grouped() {
        assert_eq!(Num(-1e308).to_string(), "-1e308");
        assert_eq!(Num(2.5).to_string(), "2.5");
        assert_eq!(Num(0.0).to_string(), "0");
        assert_eq!(Num(1e-7).to_string(), "1e-7");
        assert_eq!(thousands(1793), "1,793");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1_000_000), "1,000,000");
    }
}
