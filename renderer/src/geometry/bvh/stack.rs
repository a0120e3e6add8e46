//! The fixed-size traversal stack every BVH traversal pushes its deferred nodes on.

use std::mem::MaybeUninit;

/// A traversal stack: a fixed array (left uninitialised: it is written before it is read),
/// spilling to the heap only for unusually deep trees.
pub(crate) struct Stack<T: Copy> {
    items: [MaybeUninit<T>; 64],
    len: usize,
    spill: Vec<T>,
}

impl<T: Copy> Stack<T> {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Stack {
            items: [const { MaybeUninit::uninit() }; 64],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline(always)]
    pub(crate) fn push(&mut self, v: T) {
        if self.len < self.items.len() {
            self.items[self.len].write(v);
        } else {
            self.spill.push(v);
        }
        self.len += 1;
    }

    #[inline(always)]
    pub(crate) fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        if self.len < self.items.len() {
            // SAFETY: slots below `len` (at most the array's length) were written by `push`.
            Some(unsafe { self.items[self.len].assume_init() })
        } else {
            self.spill.pop()
        }
    }
}
