//! A value reached only through `&mut`: `Sync` whatever it holds, as a `#[pyclass]` must be.

/// Like the standard library's unstable `Exclusive`: a shared reference to it gives no access
/// to the value, so sharing one between threads cannot race.
pub struct Exclusive<T>(T);

// SAFETY: `&Exclusive<T>` exposes nothing of `T`; access needs `&mut`, which is unique.
unsafe impl<T: Send> Sync for Exclusive<T> {}

impl<T> Exclusive<T> {
    pub fn new(value: T) -> Exclusive<T> {
        Exclusive(value)
    }

    pub fn get_mut(&mut self) -> &mut T {
        &mut self.0
    }

    pub fn into_inner(self) -> T {
        self.0
    }
}
