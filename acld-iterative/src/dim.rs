//! Matrix dimensions known at compile time for the common sizes.
//!
//! The kernels here run on `(n + 1) x (n + 1)` complex and `2n x 2n` real matrices
//! for a few patches, where loop and bounds-check overhead costs more than the
//! arithmetic. They are written once, generic over [`Dim`], and [`with_dim!`]
//! instantiates them with the dimension as a constant for the sizes of one and two
//! patches (so the compiler unrolls them) and as a runtime value otherwise.

/// A matrix dimension.
pub(crate) trait Dim: Copy {
    fn get(self) -> usize;
}

/// A dimension fixed at compile time.
#[derive(Clone, Copy)]
pub(crate) struct Fixed<const M: usize>;

impl<const M: usize> Dim for Fixed<M> {
    #[inline(always)]
    fn get(self) -> usize {
        M
    }
}

/// A dimension known at run time only.
#[derive(Clone, Copy)]
pub(crate) struct Dyn(pub(crate) usize);

impl Dim for Dyn {
    #[inline(always)]
    fn get(self) -> usize {
        self.0
    }
}

/// `with_dim!(m, [2, 3], d => body)`: `body` with `d` a [`Fixed`] dimension when
/// `m` is one of the listed sizes, else `Dyn(m)`.
macro_rules! with_dim {
    ($m:expr, [$($c:literal),*], $d:ident => $body:expr) => {
        match $m {
            $($c => {
                let $d = $crate::dim::Fixed::<$c>;
                $body
            })*
            other => {
                let $d = $crate::dim::Dyn(other);
                $body
            }
        }
    };
}
pub(crate) use with_dim;
