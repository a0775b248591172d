//! Friction torque of the dry clutch (docs/MODEL.md eqs. 14-16).
//!
//! Slip (`|ω_rel| ≥ ω_0`): `T_c = sgn(ω_rel)·R·μ(ω_rel)·n_c` (Coulomb, default) or the paper's
//! `sgn(ω_rel)·min(|T_e|, R·μ·n_c)` (`paper_torque_cap`). Stick band (`|ω_rel| < ω_0`):
//! `T_c = s_c·ω_rel` with `s_c = T_c|_{ω_0}/ω_0`, continuous at the band edge.
//!
//! The band is stiff (`s_c/J_red` ≈ 3·10⁴ 1/s), so the torque is found implicitly with the
//! slip speed at the end of the sub-step (backward Euler on `ω_rel`): inside the band the
//! linear law is solved exactly, so lock-up is reached and held without ringing. Outside, `μ`
//! is taken at the slip predicted by one fixed-point pass.
//!
//! Fade (docs/MODEL.md §6.5): a hot surface lowers `μ` by [`FrictionParams::fade`], down to
//! [`MIN_FADED_MU`]; the plant takes the surface temperature at the start of each control period
//! ([`Friction::faded`]), so the law stays a function of the slip within the period.

use crate::declare::{entries, parameters, range, within, ANY};
use crate::numeric::{gather_fields, Real, SameBits};

parameters! {
    /// Friction torque of the dry clutch.
    pub struct FrictionParams {
        /// `R` \[m\], effective friction radius, both faces (2 × 0.09 m mean radius). Default 0.18 (S).
        radius: f64 = 0.18, "S",
            range(0.02, 1.0, "m", "default 0.18 (both faces); clutch discs of 180-430 mm");
        /// `[c_1, c_2, c_3, c_4]`: `μ = c_4·v³ + c_3·v² + c_2·v + c_1` with `v = R·|ω_rel|` \[m/s\]
        /// (capped at `max_sliding_speed`);
        /// units \[-\], \[s/m\], \[s²/m²\], \[s³/m³\]. Default [0.28, 8e-3, −2.4e-4, 2.5e-6]: μ rises
        /// monotonically from 0.28 at rest to 0.37 at 32 m/s (R; a rising μ(v) avoids judder).
        coefficients: [f64; 4] = [0.28, 8e-3, -2.4e-4, 2.5e-6], "R",
            entries(&[
                within(0.05, 1.0, "-", "default 0.28; dry linings: μ of 0.2-0.5"),
                within(-0.1, 0.1, "s/m", "default 8e-3"),
                within(-0.01, 0.01, "s²/m²", "default -2.4e-4"),
                within(-1e-3, 1e-3, "s³/m³", "default 2.5e-6"),
            ]);
        /// `ω_0` \[rad/s\], half-width of the stick band. Default 1 (R).
        stick_speed: f64 = 1.0, "R",
            range(0.01, 10.0, "rad/s", "default 1");
        /// Use the paper's `T_c = sgn(ω_rel)·min(T_e, R·μ·n_c)` cap instead of plain Coulomb
        /// friction. Default false (the cap stops the clutch from ever braking the engine).
        paper_torque_cap: bool = false, "–",
            ANY;
        /// Multiplier on `μ`, for domain randomisation of the lining. Default 1.
        scale: f64 = 1.0, "–",
            range(0.1, 3.0, "-", "default 1; randomised 0.6-1.15");
        /// Sliding speed \[m/s\] up to which the polynomial holds; beyond it `μ` keeps its value
        /// there (the default polynomial is fitted over 0-40 m/s and would grow without bound).
        /// Default 40 (R).
        max_sliding_speed: f64 = 40.0, "R",
            range(1.0, 200.0, "m/s", "default 40");
        /// `dμ/dv` \[1/(m/s)\], a slope added to the polynomial, `μ += slope·v` (same `v`, capped
        /// alike). Default 0 (neutral). A negative slope is a glazed or contaminated lining
        /// (−0.002 … 0, L; docs/MODEL.md §6.5): it feeds energy into the driveline's torsional
        /// modes while slipping (judder).
        slope: f64 = 0.0, "L",
            range(-0.02, 0.02, "1/(m/s)", "glazed linings: -0.002 … 0");
        /// `T_fade` \[°C\], surface temperature above which the lining fades. Default 200 (L:
        /// organic linings).
        fade_temperature: f64 = 200.0, "L",
            range(50.0, 600.0, "°C", "organic linings: ≈ 200");
        /// `k_fade` \[1/K\], fade: `μ −= s_μ·k_fade·(T_s − T_fade)` above `T_fade`, down to
        /// [`MIN_FADED_MU`]. Default 1e-3 (L: organic linings lose ≈ 0.1 of μ per 100 K).
        fade_rate: f64 = 1e-3, "L",
            range(0.0, 0.01, "1/K", "organic linings: ≈ 0.001");
    }
    relations(s, v) {
        // μ must stay positive over any slip an engagement can reach (0..1000 rad/s).
        if s.coefficients.iter().all(|c| c.is_finite()) && s.scale.is_finite() {
            if let Some(w) = (0..=1000).map(f64::from).find(|&w| s.mu(w) <= 0.0) {
                v.broken(
                    "coefficients",
                    format!("{:?}", s.coefficients),
                    format!("μ ≤ 0 at ω_rel = {w} rad/s"),
                );
            }
        }
    }
}

/// Smallest friction coefficient a faded lining keeps \[-\] (R: a glowing organic lining still
/// grips; keeps μ positive at any temperature).
pub const MIN_FADED_MU: f64 = 0.05;

impl FrictionParams {
    /// `μ(ω_rel)`, the friction coefficient at slip speed `|ω_rel|` \[rad/s\].
    #[inline]
    pub fn mu(&self, omega_rel: f64) -> f64 {
        mu_curve(
            self.radius,
            self.max_sliding_speed,
            self.coefficients,
            self.scale,
            self.slope,
            omega_rel,
        )
    }

    /// Fade `s_μ·k_fade·max(0, T_s − T_fade)` \[-\]: what the surface temperature `T_s` \[°C\]
    /// takes off `μ` (before the [`MIN_FADED_MU`] floor).
    #[inline]
    pub fn fade(&self, surface_temperature: f64) -> f64 {
        self.scale * self.fade_rate * (surface_temperature - self.fade_temperature).max(0.0)
    }
}

/// `μ(ω_rel)` \[-\] of the lining (docs/MODEL.md eq. 16): the cubic in the sliding speed
/// `v = min(R·|ω_rel|, v_max)` with the extra slope `s`, scaled by `s_μ`. The one home of the
/// law ([`FrictionParams::mu`] and [`Friction::mu`] evaluate it).
#[inline(always)]
pub(crate) fn mu_curve<T: Real>(
    radius: T,
    max_sliding_speed: T,
    [c1, c2, c3, c4]: [T; 4],
    scale: T,
    slope: T,
    omega_rel: T,
) -> T {
    let v = (radius * omega_rel.abs()).min(max_sliding_speed);
    scale * ((((c4 * v + c3) * v + c2 + slope) * v) + c1)
}

/// The clutch friction law, of one env (`T = f64`) or of a lane group.
#[derive(Debug, Clone, PartialEq)]
pub struct Friction<T: Real = f64> {
    /// `R` \[m\], effective friction radius.
    radius: T,
    /// `v_max` \[m/s\], sliding speed above which `μ` is held.
    max_sliding_speed: T,
    /// `c_1 … c_4` of the cubic `μ(v)`.
    coefficients: [T; 4],
    /// `s_μ` \[-\], scale of `μ`.
    scale: T,
    /// Extra slope of `μ(v)` \[s/m\].
    slope: T,
    /// `ω_0` \[rad/s\], half-width of the stick band.
    stick_speed: T,
    /// The paper's cap `min(|T_e|, R·μ·n_c)` on the slip torque.
    paper_torque_cap: T::Mask,
    /// `R·μ(ω_0)/ω_0` \[m s\]: stick-band slope per newton of clamp load.
    band_slope_per_load: T,
    /// Fade taken off `μ` \[-\] (≤ 0; 0 for a cool lining).
    mu_offset: T,
    /// Floor of the faded `μ` \[-\]: 0 without fade (so `μ` is untouched), else [`MIN_FADED_MU`].
    mu_floor: T,
    /// The parameters.
    params: T::Each<FrictionParams>,
}
/// The law's parameters are read per env (the fade at a period's start), never in lanes.
impl SameBits for FrictionParams {}

gather_fields!(Friction {
    radius,
    max_sliding_speed,
    coefficients,
    scale,
    slope,
    stick_speed,
    paper_torque_cap,
    band_slope_per_load,
    mu_offset,
    mu_floor;
    params
});

impl Friction {
    /// The law with its parameters.
    pub fn new(p: &FrictionParams) -> Self {
        Self {
            radius: p.radius,
            max_sliding_speed: p.max_sliding_speed,
            coefficients: p.coefficients,
            scale: p.scale,
            slope: p.slope,
            stick_speed: p.stick_speed,
            paper_torque_cap: p.paper_torque_cap,
            band_slope_per_load: p.radius * p.mu(p.stick_speed) / p.stick_speed,
            mu_offset: 0.0,
            mu_floor: 0.0,
            params: p.clone(),
        }
    }

    /// The law of a lining whose surface is at `surface_temperature` \[°C\]; `None` if it does
    /// not fade there (the law is `self`).
    #[inline]
    pub fn faded(&self, surface_temperature: f64) -> Option<Friction> {
        let fade = self.params.fade(surface_temperature);
        if fade <= 0.0 {
            return None;
        }
        let mut f = self.clone();
        f.mu_offset = -fade;
        f.mu_floor = MIN_FADED_MU;
        f.band_slope_per_load = f.radius * f.mu(f.stick_speed) / f.stick_speed;
        Some(f)
    }

    /// The parameters.
    pub fn params(&self) -> &FrictionParams {
        &self.params
    }
}

impl<T: Real> Friction<T> {
    /// `μ(ω_rel)` \[-\] with the fade.
    #[inline(always)]
    pub fn mu(&self, omega_rel: T) -> T {
        let law = mu_curve(
            self.radius,
            self.max_sliding_speed,
            self.coefficients,
            self.scale,
            self.slope,
            omega_rel,
        );
        (law + self.mu_offset).max(self.mu_floor)
    }

    /// Largest torque magnitude \[N m\] in slip at `|ω_rel|`, clamp load `n_c` \[N\].
    #[inline(always)]
    pub fn slip_capacity(&self, omega_rel: T, n_c: T, engine_torque: T) -> T {
        let coulomb = self.radius * self.mu(omega_rel) * n_c;
        T::select(
            self.paper_torque_cap,
            coulomb.min(engine_torque.abs()),
            coulomb,
        )
    }

    /// Explicit law `T_c(ω_rel)` \[N m\].
    #[inline(always)]
    pub fn torque(&self, omega_rel: T, n_c: T, engine_torque: T) -> T {
        let w0 = self.stick_speed;
        let slipping = omega_rel.abs().ge(w0);
        let slip = self
            .slip_capacity(omega_rel, n_c, engine_torque)
            .copysign(omega_rel);
        let band = self.slip_capacity(w0, n_c, engine_torque) / w0 * omega_rel;
        T::select(slipping, slip, band)
    }

    /// Solves `ω⁺ = ω* − g·T_c(ω⁺)` for the clutch torque \[N m\], where `ω*` is the slip
    /// speed the step would reach without friction and `g = h·(1/J_e + 1/J_c2)`.
    #[inline(always)]
    pub fn solve(&self, omega_free: T, g: T, n_c: T, engine_torque: T) -> T {
        let w0 = self.stick_speed;
        let coulomb_slope = self.band_slope_per_load * n_c;
        let slope = T::select(
            self.paper_torque_cap,
            coulomb_slope.min(engine_torque.abs() / w0),
            coulomb_slope,
        );
        // Stuck if the band law alone stops the slip inside the band: |ω*|/(1 + g·s) < ω_0
        // (tested without the division, which only the stuck case needs).
        let damped = T::splat(1.0) + g * slope;
        let stuck = omega_free.abs().lt(w0 * damped);
        let band = slope * omega_free / damped;
        if T::all(stuck) {
            return band;
        }
        // The root lies outside the band with the sign of ω*: friction may bring the slip down
        // to the band edge within this step, never across it (the torque that reaches the edge
        // is `excess/g`). μ is taken at the slip predicted with μ(ω*): one fixed-point pass,
        // error O(h²).
        let excess = omega_free.abs() - w0;
        let capped = |capacity: T| T::select((g * capacity).lt(excess), capacity, excess / g);
        let first = capped(self.slip_capacity(omega_free, n_c, engine_torque));
        let predicted = omega_free.abs() - g * first;
        let slipping =
            capped(self.slip_capacity(predicted, n_c, engine_torque)).copysign(omega_free);
        T::select(stuck, band, slipping)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuous_at_band_edge() {
        let f = Friction::new(&FrictionParams::default());
        let a = f.torque(1.0 - 1e-9, 4000.0, 100.0);
        let b = f.torque(1.0 + 1e-9, 4000.0, 100.0);
        assert!((a - b).abs() < 1e-5);
    }

    #[test]
    fn fade_lowers_mu_as_documented() {
        let p = FrictionParams::default();
        let f = Friction::new(&p);
        assert!(f.faded(200.0).is_none() && f.faded(25.0).is_none());
        let hot = f.faded(300.0).unwrap();
        for w in [0.5, 5.0, 100.0] {
            // −0.001 per K above 200 °C: −0.1 at 300 °C.
            assert!((f.mu(w) - hot.mu(w) - 0.1).abs() < 1e-12, "{w}");
        }
        assert!(
            (hot.torque(0.5, 4000.0, 0.0) / f.torque(0.5, 4000.0, 0.0) - hot.mu(1.0) / f.mu(1.0))
                .abs()
                < 1e-12
        );
        assert_eq!(f.faded(2000.0).unwrap().mu(50.0), MIN_FADED_MU);
    }

    #[test]
    fn implicit_solution_satisfies_law() {
        let f = Friction::new(&FrictionParams::default());
        for &w in &[0.3, -0.7, 5.0, 150.0, -40.0] {
            let g = 1e-5 * (1.0 / 0.2 + 1.0 / 0.01);
            let torque = f.solve(w, g, 4500.0, 100.0);
            let after = w - g * torque;
            let law = f.torque(after, 4500.0, 100.0);
            assert!(
                (torque - law).abs() < 1e-3 * law.abs().max(1.0),
                "{w}: {torque} vs {law}"
            );
        }
    }
}
