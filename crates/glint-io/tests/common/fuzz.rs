//! Byte edits for the mutation (fuzz) tests of every reader: each test chooses what to
//! insert (its format's tokens), the edits themselves are the same everywhere.

/// One edit of a file's bytes; positions are taken modulo the length, so any value is valid.
#[derive(Clone, Debug)]
pub enum Edit {
    /// XOR a byte with a non-zero mask.
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, Vec<u8>),
    /// Remove up to this many bytes.
    Delete(usize, usize),
}

/// `bytes` with `edits` applied in order.
pub fn apply(mut b: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = b.len().max(1);
        match e {
            Edit::Flip(i, x) => {
                if !b.is_empty() {
                    b[i % n] ^= x | 1;
                }
            }
            Edit::Truncate(i) => b.truncate(i % n),
            Edit::Insert(i, v) => {
                let at = i % (b.len() + 1);
                b.splice(at..at, v.iter().copied());
            }
            Edit::Delete(i, k) => {
                if !b.is_empty() {
                    let at = i % n;
                    let end = (at + k).min(b.len());
                    b.drain(at..end);
                }
            }
        }
    }
    b
}

/// [`apply`] to text; the result is read back lossily (the edits may split characters).
pub fn apply_text(text: &str, edits: &[Edit]) -> String {
    String::from_utf8_lossy(&apply(text.as_bytes().to_vec(), edits)).into_owned()
}
