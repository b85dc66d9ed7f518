//! The command line's allocator: large blocks, freed, are kept for the
//! next one up to a budget, so a stage's arrays take the pages of the last
//! stage's instead of fresh ones from the system.
//!
//! A sculpture's job allocates and frees its big arrays stage after stage
//! and tile after tile (a tile's triangles, planes and layers; the mesher's
//! and the check's lists; the wall probe's grid). Returned to the system
//! when freed, each array's pages come back fresh for the next, and every
//! fresh page costs a fault and a zeroing in the kernel (more inside a
//! virtual machine that hands freed memory back to its host). Kept in
//! glibc's heap instead, they pile up: a larger mmap threshold cut the
//! faults of the 24-copy walk by a third but raised its peak by 70 MB.
//!
//! Here a block of [`LARGE`] bytes or more is its own mapping. Freed, it is
//! kept while the kept blocks total at most [`BUDGET`] (the oldest are
//! returned first); a new large block takes the smallest kept one that is
//! long enough (its tail is kept or returned), or else grows the longest
//! one with `mremap`, which keeps its pages. So the memory held
//! beyond what is live is at most [`BUDGET`]. Smaller blocks, and blocks
//! aligned past a page, are the system allocator's (glibc's, with its mmap
//! threshold fixed at 1 MB by `main`).
//! What is allocated never depends on where: the output is the same bytes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::ptr::null_mut;
use std::sync::Mutex;

/// Blocks from this size up are mapped here, and kept when freed.
pub const LARGE: usize = 1 << 20;
/// The most bytes of freed blocks kept.
pub const BUDGET: usize = 32 << 20;
/// The most blocks kept.
const SLOTS: usize = 16;
/// The mapping granule.
const PAGE: usize = 4096;

/// Freed blocks, oldest first: (address, length).
struct Kept {
    blocks: [(usize, usize); SLOTS],
    count: usize,
    bytes: usize,
}

static KEPT: Mutex<Kept> = Mutex::new(Kept {
    blocks: [(0, 0); SLOTS],
    count: 0,
    bytes: 0,
});

/// Blocks to hand back to the system once the lock is let go.
type Returned = [(usize, usize); SLOTS + 1];

impl Kept {
    /// The kept block that serves `len` best: the shortest at least as
    /// long, or else the longest.
    fn take(&mut self, len: usize) -> Option<(usize, usize)> {
        let live = &self.blocks[..self.count];
        let k = live
            .iter()
            .enumerate()
            .filter(|(_, b)| b.1 >= len)
            .min_by_key(|(_, b)| b.1)
            .or_else(|| live.iter().enumerate().max_by_key(|(_, b)| b.1))?
            .0;
        let b = self.blocks[k];
        self.blocks.copy_within(k + 1..self.count, k);
        self.count -= 1;
        self.bytes -= b.1;
        Some(b)
    }

    /// Keeps `block` as the newest, and lists what the budget then pushes
    /// out (oldest first; the block itself when it is over the budget).
    fn keep(&mut self, block: (usize, usize), out: &mut Returned) -> usize {
        if block.1 > BUDGET {
            out[0] = block;
            return 1;
        }
        let mut n = 0;
        while self.count == SLOTS || self.bytes + block.1 > BUDGET {
            let old = self.blocks[0];
            self.blocks.copy_within(1..self.count, 0);
            self.count -= 1;
            self.bytes -= old.1;
            out[n] = old;
            n += 1;
        }
        self.blocks[self.count] = block;
        self.count += 1;
        self.bytes += block.1;
        n
    }
}

/// The allocator (see the module's docs).
pub struct Reuse;

/// Whether a block of `layout` is mapped here.
fn large(layout: &Layout) -> bool {
    layout.size() >= LARGE && layout.align() <= PAGE
}

/// `size` rounded up to whole pages (`size` is at least [`LARGE`], far
/// from overflowing: a layout's size is at most `isize::MAX`).
fn pages(size: usize) -> usize {
    (size + PAGE - 1) & !(PAGE - 1)
}

/// A fresh mapping of `len` bytes (zeroed), or null.
unsafe fn map(len: usize) -> *mut u8 {
    // SAFETY: an anonymous private mapping, no address asked for.
    let p = unsafe {
        libc::mmap(
            null_mut(),
            len,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
            -1,
            0,
        )
    };
    if p == libc::MAP_FAILED {
        null_mut()
    } else {
        p.cast()
    }
}

/// Returns blocks to the system.
unsafe fn unmap(blocks: &[(usize, usize)]) {
    for &(a, l) in blocks {
        // SAFETY: each block is a whole mapping of ours, or the tail of one,
        // that nothing refers to any more.
        unsafe { libc::munmap(a as *mut libc::c_void, l) };
    }
}

/// Gives a freed block to the cache.
unsafe fn release(block: (usize, usize)) {
    let mut out: Returned = [(0, 0); SLOTS + 1];
    let n = KEPT
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .keep(block, &mut out);
    // SAFETY: the blocks pushed out are no longer in the cache.
    unsafe { unmap(&out[..n]) };
}

/// A block of `len` bytes (whole pages) and how many of its first bytes
/// may hold old data (0 for a fresh mapping), or null.
unsafe fn obtain(len: usize) -> (*mut u8, usize) {
    let got = KEPT.lock().unwrap_or_else(|e| e.into_inner()).take(len);
    match got {
        // SAFETY: a fresh mapping.
        None => (unsafe { map(len) }, 0),
        Some((a, l)) if l >= len => {
            if l > len {
                // SAFETY: the tail is page-aligned and unused.
                unsafe { release((a + len, l - len)) };
            }
            (a as *mut u8, len)
        }
        Some((a, l)) => {
            // SAFETY: `a` is a whole mapping of `l` bytes, unused.
            let p = unsafe { libc::mremap(a as *mut libc::c_void, l, len, libc::MREMAP_MAYMOVE) };
            if p == libc::MAP_FAILED {
                // SAFETY: as above; then a fresh mapping.
                unsafe {
                    unmap(&[(a, l)]);
                    (map(len), 0)
                }
            } else {
                (p.cast(), l)
            }
        }
    }
}

// SAFETY: large blocks are whole mappings of at least the layout's size,
// page-aligned (so aligned for any layout sent here), each handed out once;
// everything else is the system allocator's.
unsafe impl GlobalAlloc for Reuse {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !large(&layout) {
            // SAFETY: the caller's contract, passed on.
            return unsafe { System.alloc(layout) };
        }
        // SAFETY: a whole number of pages.
        unsafe { obtain(pages(layout.size())).0 }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !large(&layout) {
            // SAFETY: the caller's contract, passed on.
            return unsafe { System.alloc_zeroed(layout) };
        }
        // SAFETY: a whole number of pages; only the bytes that may hold old
        // data are cleared (a fresh page is zero).
        unsafe {
            let (p, dirty) = obtain(pages(layout.size()));
            if !p.is_null() {
                p.write_bytes(0, dirty.min(layout.size()));
            }
            p
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if !large(&layout) {
            // SAFETY: the caller's contract, passed on.
            return unsafe { System.dealloc(ptr, layout) };
        }
        // SAFETY: a block this allocator mapped, now free.
        unsafe { release((ptr as usize, pages(layout.size()))) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract: a valid size for this alignment.
        let new = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        match (large(&layout), large(&new)) {
            // SAFETY: the caller's contract, passed on.
            (false, false) => unsafe { System.realloc(ptr, layout, new_size) },
            (true, true) => {
                let (old_len, new_len) = (pages(layout.size()), pages(new_size));
                if old_len == new_len {
                    return ptr;
                }
                // SAFETY: `ptr` is a whole mapping of `old_len` bytes; its
                // pages move with it.
                let p = unsafe { libc::mremap(ptr.cast(), old_len, new_len, libc::MREMAP_MAYMOVE) };
                if p == libc::MAP_FAILED {
                    null_mut()
                } else {
                    p.cast()
                }
            }
            _ => {
                // SAFETY: a new block, the common bytes copied, the old freed.
                unsafe {
                    let p = self.alloc(new);
                    if !p.is_null() {
                        std::ptr::copy_nonoverlapping(ptr, p, layout.size().min(new_size));
                        self.dealloc(ptr, layout);
                    }
                    p
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_kept_within_the_budget_and_served_best_first() {
        let mut k = Kept {
            blocks: [(0, 0); SLOTS],
            count: 0,
            bytes: 0,
        };
        let mut out: Returned = [(0, 0); SLOTS + 1];
        let mb = 1 << 20;
        assert_eq!(k.keep((1 << 40, 8 * mb), &mut out), 0);
        assert_eq!(k.keep((2 << 40, 4 * mb), &mut out), 0);
        assert_eq!(k.keep((3 << 40, 16 * mb), &mut out), 0);
        // The shortest long enough.
        assert_eq!(k.take(5 * mb), Some((1 << 40, 8 * mb)));
        // None long enough: the longest.
        assert_eq!(k.take(20 * mb), Some((3 << 40, 16 * mb)));
        assert_eq!((k.count, k.bytes), (1, 4 * mb));
        // Over the budget: the oldest go first.
        assert_eq!(k.keep((4 << 40, 20 * mb), &mut out), 0);
        assert_eq!(k.keep((5 << 40, 10 * mb), &mut out), 1);
        assert_eq!(out[0], (2 << 40, 4 * mb));
        assert_eq!(k.bytes, 30 * mb);
        // A block past the whole budget is not kept.
        assert_eq!(k.keep((6 << 40, BUDGET + PAGE), &mut out), 1);
        assert_eq!(out[0], (6 << 40, BUDGET + PAGE));
        assert!(k.bytes <= BUDGET && k.count <= SLOTS);
    }

    #[test]
    fn large_blocks_hold_their_bytes_through_growth_and_reuse() {
        let a = Reuse;
        let l = Layout::from_size_align(3 * LARGE, 8).unwrap();
        // SAFETY: blocks of `l`, used within their sizes, freed once.
        unsafe {
            let p = a.alloc(l);
            assert!(!p.is_null());
            p.write_bytes(7, l.size());
            let q = a.realloc(p, l, 5 * LARGE);
            assert!((0..l.size()).step_by(4096).all(|i| *q.add(i) == 7));
            a.dealloc(q, Layout::from_size_align(5 * LARGE, 8).unwrap());
            // A zeroed block from the kept ones is zero.
            let z = a.alloc_zeroed(l);
            assert!((0..l.size()).all(|i| *z.add(i) == 0));
            a.dealloc(z, l);
        }
    }
}
