//! The constants of `crate::elementary` for each precision: `1/n!` (in their own module so that
//! `scalar`, which types them per precision, does not import `elementary`, which uses `scalar`).

/// `1/n!` for `n = 0…20` (each `n!` exact in `f64`; the quotients correctly rounded).
pub(crate) const INV_FACTORIAL_F64: [f64; 21] = {
    let mut t = [1.0; 21];
    let mut f = 1.0;
    let mut n = 1;
    while n < 21 {
        f *= n as f64;
        t[n] = 1.0 / f;
        n += 1;
    }
    t
};

/// [`INV_FACTORIAL_F64`] rounded to `f32`.
pub(crate) const INV_FACTORIAL_F32: [f32; 21] = {
    let mut t = [0.0; 21];
    let mut n = 0;
    while n < 21 {
        t[n] = INV_FACTORIAL_F64[n] as f32;
        n += 1;
    }
    t
};
