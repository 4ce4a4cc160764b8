//! "Did you mean ...?": the name a misspelt one most likely meant, for error messages of
//! every loader.

/// Edit distance (insertions, deletions, substitutions and swaps of neighbours: the
/// optimal string alignment distance), case-insensitive.
fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.to_lowercase().chars().collect();
    let b: Vec<char> = b.to_lowercase().chars().collect();
    // d[i][j]: distance between a[..i] and b[..j].
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    d[0] = (0..=b.len()).collect();
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (d[i - 1][j] + 1).min(d[i][j - 1] + 1).min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = best;
        }
    }
    d[a.len()][b.len()]
}

/// The candidate closest to `word`, when it is close enough to be a likely typo.
pub fn suggest<'c>(word: &str, candidates: &[&'c str]) -> Option<&'c str> {
    let len = word.chars().count();
    // The distance costs len x candidate length: a long value (from a file) is no typo.
    if len > 256 {
        return None;
    }
    let limit = (len / 3).clamp(1, 3);
    candidates
        .iter()
        .map(|c| (edit_distance(word, c), *c))
        .filter(|(d, _)| *d <= limit && *d < len.max(1))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions() {
        assert_eq!(suggest("radiu", &["center", "radius", "material"]), Some("radius"));
        assert_eq!(suggest("centre", &["center", "radius"]), Some("center"));
        assert_eq!(suggest("colour", &["color"]), Some("color"));
        assert_eq!(suggest("Radius", &["radius"]), Some("radius"));
        assert_eq!(suggest("banana", &["center", "radius"]), None);
        assert_eq!(suggest("x", &["u", "v"]), None);
        assert_eq!(suggest("ir", &["ior", "tint"]), Some("ior"));
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("acse", "aces"), 1);
        assert_eq!(suggest("acse", &["clamp", "reinhard", "aces"]), Some("aces"));
    }

    #[test]
    fn long_words_are_not_compared() {
        assert_eq!(suggest(&"a".repeat(300), &["a"]), None);
    }
}
