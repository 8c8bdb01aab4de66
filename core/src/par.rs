//! Two independent pieces of work on two cores where the `parallel` feature has rayon,
//! one after the other where it does not (wasm32).

/// `(a(), b())`, on the rayon pool with the `parallel` feature ([`rayon::join`]), else in
/// order. Both closures always run: where one result makes the other moot the caller
/// pays for it in CPU, not in wall time.
pub fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    #[cfg(feature = "parallel")]
    {
        rayon::join(a, b)
    }
    #[cfg(not(feature = "parallel"))]
    {
        (a(), b())
    }
}
