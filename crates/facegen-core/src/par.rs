//! Data parallelism in one place: rayon with the `parallel` feature (the default), the same
//! calls run one item after another without it.
//!
//! Every module imports `crate::par::prelude::*` instead of `rayon::prelude::*` and writes
//! `par_iter`, `into_par_iter`, `par_chunks_mut`, `flat_map_iter`, `map_init`, ... as with
//! rayon. Without the feature those names are the sequential iterators of `std` (and the few
//! rayon-only adapters are defined on every iterator below). The results are the same but for
//! the order of the few floating-point sums that rayon splits (`sum` of a parallel iterator).

/// The rayon traits, or their sequential stand-ins.
pub(crate) mod prelude {
    #[cfg(feature = "parallel")]
    pub(crate) use rayon::prelude::*;

    #[cfg(not(feature = "parallel"))]
    pub(crate) use super::serial::*;
}

/// Threads a parallel loop is split over (1 without the `parallel` feature).
pub(crate) fn threads() -> usize {
    #[cfg(feature = "parallel")]
    {
        rayon::current_num_threads()
    }
    #[cfg(not(feature = "parallel"))]
    {
        1
    }
}

/// Values (scratch buffers) that parallel tasks borrow and give back, so that each is made once
/// per thread at work rather than once per task.
pub(crate) struct Pool<T>(std::sync::Mutex<Vec<T>>);

impl<T: Default> Pool<T> {
    pub(crate) fn new() -> Self {
        Self(std::sync::Mutex::new(Vec::new()))
    }

    /// `f` with a value of the pool (a new one where none is free), given back afterwards.
    pub(crate) fn with<R>(&self, f: impl FnOnce(&mut T) -> R) -> R {
        let lock = || {
            self.0
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
        };
        let mut value = lock().pop().unwrap_or_default();
        let result = f(&mut value);
        lock().push(value);
        result
    }
}

/// rayon's entry points and adapters as `std` iterators.
#[cfg(not(feature = "parallel"))]
mod serial {
    /// `into_par_iter()`: `into_iter()`.
    pub(crate) trait IntoParallelIterator: IntoIterator + Sized {
        fn into_par_iter(self) -> Self::IntoIter {
            self.into_iter()
        }
    }
    impl<I: IntoIterator> IntoParallelIterator for I {}

    /// `par_iter()`: `iter()`.
    pub(crate) trait IntoParallelRefIterator<'a> {
        type Iter: Iterator;
        fn par_iter(&'a self) -> Self::Iter;
    }
    impl<'a, C: 'a + ?Sized> IntoParallelRefIterator<'a> for C
    where
        &'a C: IntoIterator,
    {
        type Iter = <&'a C as IntoIterator>::IntoIter;
        fn par_iter(&'a self) -> Self::Iter {
            self.into_iter()
        }
    }

    /// `par_iter_mut()`: `iter_mut()`.
    pub(crate) trait IntoParallelRefMutIterator<'a> {
        type Iter: Iterator;
        fn par_iter_mut(&'a mut self) -> Self::Iter;
    }
    impl<'a, C: 'a + ?Sized> IntoParallelRefMutIterator<'a> for C
    where
        &'a mut C: IntoIterator,
    {
        type Iter = <&'a mut C as IntoIterator>::IntoIter;
        fn par_iter_mut(&'a mut self) -> Self::Iter {
            self.into_iter()
        }
    }

    /// `par_chunks*()` on slices: `chunks*()`.
    pub(crate) trait ParallelSlice<T> {
        fn par_chunks(&self, size: usize) -> std::slice::Chunks<'_, T>;
        fn par_chunks_exact(&self, size: usize) -> std::slice::ChunksExact<'_, T>;
    }
    impl<T> ParallelSlice<T> for [T] {
        fn par_chunks(&self, size: usize) -> std::slice::Chunks<'_, T> {
            self.chunks(size)
        }
        fn par_chunks_exact(&self, size: usize) -> std::slice::ChunksExact<'_, T> {
            self.chunks_exact(size)
        }
    }

    /// `par_chunks_mut()` on slices: `chunks_mut()`.
    pub(crate) trait ParallelSliceMut<T> {
        fn par_chunks_mut(&mut self, size: usize) -> std::slice::ChunksMut<'_, T>;
    }
    impl<T> ParallelSliceMut<T> for [T] {
        fn par_chunks_mut(&mut self, size: usize) -> std::slice::ChunksMut<'_, T> {
            self.chunks_mut(size)
        }
    }

    /// rayon's adapters that `std` spells otherwise: `flat_map_iter` is `flat_map`, the
    /// `*_init` forms make their state once.
    pub(crate) trait ParallelIterator: Iterator + Sized {
        fn flat_map_iter<U: IntoIterator, F: FnMut(Self::Item) -> U>(
            self,
            f: F,
        ) -> std::iter::FlatMap<Self, U, F> {
            self.flat_map(f)
        }

        fn try_for_each_init<S, E>(
            mut self,
            init: impl FnOnce() -> S,
            mut f: impl FnMut(&mut S, Self::Item) -> Result<(), E>,
        ) -> Result<(), E> {
            let mut state = init();
            self.try_for_each(|x| f(&mut state, x))
        }

        fn for_each_init<S>(self, init: impl FnOnce() -> S, mut f: impl FnMut(&mut S, Self::Item)) {
            let mut state = init();
            self.for_each(|x| f(&mut state, x));
        }
    }
    impl<I: Iterator> ParallelIterator for I {}
}
