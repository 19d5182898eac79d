//! The thesis's closed forms for the multi-UAV methods (section 3-3-3), in edges, for a square
//! area of `N` points and `M` UAVs (`r` from (3-22) with `l_x = l_y = 1`).

/// The sensor radius of `N` points on the unit square (3-22).
pub fn radius_unit_square(n: f64) -> f64 {
    1.0 / (3f64.powf(0.25) * 1.5f64.sqrt() * n.sqrt())
}

/// Boxes' edges on top of `N` (3-28): `(3/4)^(1/4) sqrt(N) (M - 1)`.
pub fn boxes_loss(n: f64, m: f64) -> f64 {
    0.75f64.powf(0.25) * n.sqrt() * (m - 1.0)
}

/// Flower's edges on top of `N` (3-51), with `u` from (3-35).
pub fn flower_loss(n: f64, m: f64) -> f64 {
    let r = radius_unit_square(n);
    let s3 = 3f64.sqrt();
    let u = s3 * r - 2.0 * s3 * r / m + 3.0 * r;
    (u * u / (3.0 * s3 * r * r) - u / (s3 * r) - 2.0 * u / (3.0 * r)) * m
        + (u / (2.0 * s3 * r) + u / (3.0 * r)) * m * m
}

/// Lanes' edges on top of `N` (3-53): `2 M^2 - 2 M`.
pub fn lanes_loss(m: f64) -> f64 {
    2.0 * m * m - 2.0 * m
}
