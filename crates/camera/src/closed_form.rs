//! Rays against the two shapes most pixels meet, in closed form: cylinders (the shipped arm's
//! links, the cup) and boxes (the table, the sponge). parry casts rays on a cylinder by GJK
//! (iterative, a few hundred nanoseconds, stopping within a tolerance of the surface that
//! reaches millimetres at a rim) and on a box through its general segment clipper; these are
//! the exact solutions, on parry's own shapes and with its `solid` convention (a ray starting
//! inside hits at 0). Rays come in the shape's own frame.

use rapier3d::math::{Real, Vector};
use rapier3d::parry::query::Ray;
use rapier3d::parry::shape::{Cuboid, Cylinder};

/// Where `ray` enters `cylinder` (along y), no farther than `max`: the time of impact and the
/// outward normal there.
pub(crate) fn cylinder(cylinder: &Cylinder, ray: &Ray, max: Real) -> Option<(Real, Vector)> {
    let (o, d) = (ray.origin, ray.dir);
    let (h, r) = (cylinder.half_height, cylinder.radius);
    let radial = o.x * o.x + o.z * o.z - r * r;
    let in_slab = o.y.abs() <= h;
    if radial <= 0.0 && in_slab {
        return Some((0.0, Vector::Y));
    }
    let mut best: Option<(Real, Vector)> = None;
    // The side, entered from outside the infinite cylinder while moving towards its axis.
    let a = d.x * d.x + d.z * d.z;
    let b = o.x * d.x + o.z * d.z;
    if radial > 0.0 && a > 0.0 && b < 0.0 {
        let disc = b * b - a * radial;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / a;
            if t <= max && (o.y + t * d.y).abs() <= h {
                best = Some((t, Vector::new(o.x + t * d.x, 0.0, o.z + t * d.z) / r));
            }
        }
    }
    // The cap on the side the ray comes from.
    if !in_slab {
        let (cap, toward) = if o.y > h {
            (h, d.y < 0.0)
        } else {
            (-h, d.y > 0.0)
        };
        if toward {
            let t = (cap - o.y) / d.y;
            let (x, z) = (o.x + t * d.x, o.z + t * d.z);
            if t <= max && x * x + z * z <= r * r && best.is_none_or(|(s, _)| t < s) {
                best = Some((t, Vector::new(0.0, cap.signum(), 0.0)));
            }
        }
    }
    best
}

/// Where `ray` enters `cuboid` (centred, axis-aligned), no farther than `max`: the slabs'
/// latest entry, if it comes before their earliest exit.
pub(crate) fn cuboid(cuboid: &Cuboid, ray: &Ray, max: Real) -> Option<(Real, Vector)> {
    let (o, d, h) = (ray.origin, ray.dir, cuboid.half_extents);
    let (mut enter, mut exit, mut axis) = (Real::NEG_INFINITY, max, 0usize);
    for i in 0..3 {
        let (oi, di, hi) = (o[i], d[i], h[i]);
        if di == 0.0 {
            if oi.abs() > hi {
                return None;
            }
            continue;
        }
        let (a, b) = ((-hi - oi) / di, (hi - oi) / di);
        let (near, far) = if a < b { (a, b) } else { (b, a) };
        if near > enter {
            (enter, axis) = (near, i);
        }
        exit = exit.min(far);
    }
    if enter > exit || exit < 0.0 {
        return None;
    }
    if enter <= 0.0 {
        return Some((0.0, Vector::Z));
    }
    let mut normal = Vector::ZERO;
    normal[axis] = -d[axis].signum();
    Some((enter, normal))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::math::{Pose, Rotation};
    use rapier3d::parry::query::RayCast;

    /// The closed form on a posed cylinder, in the world.
    fn world_cast(shape: &Cylinder, pose: &Pose, ray: &Ray, max: Real) -> Option<(Real, Vector)> {
        let local = Ray::new(
            pose.inverse_transform_point(ray.origin),
            pose.rotation.inverse() * ray.dir,
        );
        cylinder(shape, &local, max).map(|(t, n)| (t, pose.rotation * n))
    }

    const H: Real = 0.2;
    const R: Real = 0.05;

    fn inside(pose: &Pose, point: Vector) -> bool {
        let p = pose.inverse_transform_point(point);
        p.x.hypot(p.z) <= R && p.y.abs() <= H
    }

    /// The first time `ray` is inside, marched in 0.1 mm steps and bisected.
    fn marched(pose: &Pose, ray: &Ray, max: Real) -> Option<Real> {
        let step = 1e-4 / ray.dir.length();
        let mut t = 0.0;
        while t <= max {
            if inside(pose, ray.point_at(t)) {
                let (mut lo, mut hi) = ((t - step).max(0.0), t);
                if t == 0.0 {
                    return Some(0.0);
                }
                for _ in 0..40 {
                    let mid = (lo + hi) / 2.0;
                    if inside(pose, ray.point_at(mid)) {
                        hi = mid
                    } else {
                        lo = mid
                    }
                }
                return Some(hi);
            }
            t += step;
        }
        None
    }

    /// Against the ray marched through the exact solid: the same hits and times, outward unit
    /// normals on the side and the caps. (parry's GJK, which this replaces, stopped up to
    /// millimetres off the surface at rims and gave normals of its last simplex.)
    #[test]
    fn agrees_with_the_solid_marched_along_rays_from_every_side() {
        let cylinder = Cylinder::new(H, R);
        let pose = Pose::from_parts(
            Vector::new(0.3, -0.1, 0.2),
            Rotation::from_euler(rapier3d::glamx::EulerRot::ZYX, 0.4, -0.7, 1.1),
        );
        let mut next = uniform(12345);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..3000 {
            let origin = pose.translation + Vector::new(next(), next(), next()) * 0.5;
            let aim = pose.translation + Vector::new(next(), next(), next()) * 0.12;
            let ray = Ray::new(origin, (aim - origin) * (0.5 + next().abs()));
            let max = 2.0;
            match (
                world_cast(&cylinder, &pose, &ray, max),
                marched(&pose, &ray, max),
            ) {
                (Some((t, n)), Some(reference)) => {
                    hits += 1;
                    assert!(
                        (t - reference).abs() * ray.dir.length() < 2e-4,
                        "{t} vs {reference}"
                    );
                    if t > 0.0 {
                        let p = pose.inverse_transform_point(ray.point_at(t));
                        let local = pose.rotation.inverse() * n;
                        let expected = if (p.y.abs() - H).abs() < 1e-5 {
                            Vector::new(0.0, p.y.signum(), 0.0)
                        } else {
                            Vector::new(p.x, 0.0, p.z).normalize()
                        };
                        assert!(
                            (local - expected).length() < 1e-4,
                            "{local:?} vs {expected:?}"
                        );
                        assert!(n.dot(ray.dir) < 0.0, "an entering hit faces the ray");
                    }
                }
                (None, None) => misses += 1,
                (Some((t, _)), None) => {
                    // A chord shorter than the march's step: a graze of the surface.
                    let p = pose.inverse_transform_point(ray.point_at(t));
                    let off = (p.x.hypot(p.z) - R).abs().min((p.y.abs() - H).abs());
                    assert!(off < 1e-5, "a hit off the surface at {p:?}");
                }
                (None, Some(reference)) => panic!("missed a hit at {reference}"),
            }
        }
        assert!(hits > 300 && misses > 300, "{hits} hits, {misses} misses");
    }

    /// Against parry's cast on boxes (exact, by clipping): the same hits, times and normals.
    #[test]
    fn boxes_agree_with_parry() {
        let shape = Cuboid::new(Vector::new(0.2, 0.05, 0.1));
        let mut next = uniform(987);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20_000 {
            let origin = Vector::new(next(), next(), next()) * 0.5;
            let aim = Vector::new(next(), next(), next()) * 0.25;
            let ray = Ray::new(origin, (aim - origin) * (0.5 + next().abs()));
            let ours = cuboid(&shape, &ray, 3.0);
            let parry = shape.cast_local_ray_and_get_normal(&ray, 3.0, true);
            match (ours, parry) {
                (Some((t, n)), Some(hit)) => {
                    hits += 1;
                    assert!(
                        (t - hit.time_of_impact).abs() < 1e-5,
                        "{t} vs {}",
                        hit.time_of_impact
                    );
                    if t > 0.0 {
                        assert_eq!(n, hit.normal);
                    }
                }
                (None, None) => misses += 1,
                (a, b) => panic!("{a:?} vs {b:?} for {ray:?}"),
            }
        }
        assert!(hits > 2000 && misses > 2000, "{hits} hits, {misses} misses");
    }

    /// Numbers uniform in [-1, 1) from a xorshift stream: the same rays every run.
    fn uniform(mut state: u32) -> impl FnMut() -> Real {
        move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as Real / u32::MAX as Real * 2.0 - 1.0
        }
    }
}
