//! Large arrays that a build fills once, front to back (build primitives, nodes, triangle
//! blocks): on Linux they ask the kernel for transparent huge pages (`MADV_HUGEPAGE`, as
//! Embree does for its build arrays), so that first touching them costs one page fault per
//! 2 MiB instead of one per 4 KiB. Page faults on fresh output arrays were a fifth of a
//! mesh build's time (docs/perf.md, issue 11, session 6). A hint only: contents and
//! results are the same with or without it, and elsewhere it is a plain `with_capacity`.

/// Arrays smaller than this stay on ordinary pages: a huge page would round them up for
/// little gain.
#[cfg(target_os = "linux")]
const MIN_BYTES: usize = 4 << 20;

/// `Vec::with_capacity(n)`, on huge pages where the OS offers them (see the module docs).
pub(crate) fn vec_with_capacity<T>(n: usize) -> Vec<T> {
    let v = Vec::with_capacity(n);
    advise(v.as_ptr() as usize, v.capacity() * std::mem::size_of::<T>());
    v
}

#[cfg(target_os = "linux")]
fn advise(addr: usize, len: usize) {
    if len < MIN_BYTES {
        return;
    }
    // madvise wants page-aligned ranges: the whole pages inside the allocation.
    const PAGE: usize = 4096;
    let start = (addr + PAGE - 1) & !(PAGE - 1);
    let end = (addr + len) & !(PAGE - 1);
    if end > start {
        // SAFETY: [start, end) lies inside an allocation this process owns, and
        // MADV_HUGEPAGE changes only how it is backed, never its contents. A failure (no
        // THP in this kernel) leaves ordinary pages, which is fine.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_addr: usize, _len: usize) {}

#[cfg(test)]
mod tests {
    #[test]
    fn large_and_small_arrays_behave_like_vecs() {
        for n in [0usize, 10, 3 << 20] {
            let mut v: Vec<u32> = super::vec_with_capacity(n);
            assert!(v.capacity() >= n && v.is_empty());
            v.extend(0..n as u32);
            assert!(v.iter().enumerate().all(|(i, &x)| x == i as u32));
        }
    }
}
