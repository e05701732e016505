//! Layout of the state vector: where each physical quantity sits for ν modes, as named
//! accessors so that no code spells an offset such as `ν + 3` itself.
//!
//! | index | symbol | meaning |
//! |---|---|---|
//! | 0 | ℓ = rθ | deployed unstretched length [m] |
//! | 1..=ν | q_i | modal coordinates [m] |
//! | ν+1, ν+2 | α, β | in-plane and out-of-plane angles [rad] |
//! | ν+3 | u₁ = ℓ̇ | reel rate [m/s] |
//! | ν+4..=2ν+3 | u_{1+i} = q̇_i | modal rates [m/s] |
//! | 2ν+4, 2ν+5 | α̇, β̇ | angle rates [rad/s] |
//! | 2ν+6..=2ν+8 | J₁, J₂, J_τ | impulse of the in-plane, out-of-plane and axial thrusters [N·s] |

use std::ops::Range;

/// Index map of the state vector for ν modes (see the module table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    nu: usize,
}

impl StateLayout {
    /// The layout for `nu` modes.
    #[inline(always)]
    pub const fn new(nu: usize) -> Self {
        Self { nu }
    }

    /// Number of modes ν.
    #[inline(always)]
    pub const fn modes(self) -> usize {
        self.nu
    }

    /// Dimension of the state vector, 2ν + 9.
    #[inline(always)]
    pub const fn dim(self) -> usize {
        2 * self.nu + 9
    }

    /// Index of the deployed length ℓ, the same for every ν.
    pub const LENGTH: usize = 0;

    /// Deployed unstretched length ℓ [m].
    #[inline(always)]
    pub const fn length(self) -> usize {
        Self::LENGTH
    }

    /// Modal coordinate q_i, `i` in 0..ν [m].
    #[inline(always)]
    pub const fn modal(self, i: usize) -> usize {
        1 + i
    }

    /// The ν modal coordinates q.
    #[inline(always)]
    pub const fn modal_coords(self) -> Range<usize> {
        1..1 + self.nu
    }

    /// In-plane angle α [rad].
    #[inline(always)]
    pub const fn alpha(self) -> usize {
        self.nu + 1
    }

    /// Out-of-plane angle β [rad].
    #[inline(always)]
    pub const fn beta(self) -> usize {
        self.nu + 2
    }

    /// Reel rate u₁ = ℓ̇ [m/s]; the first of the axial rates u = (u₁, q̇).
    #[inline(always)]
    pub const fn reel_rate(self) -> usize {
        self.nu + 3
    }

    /// Modal rate q̇_i, `i` in 0..ν [m/s].
    #[inline(always)]
    pub const fn modal_rate(self, i: usize) -> usize {
        self.nu + 4 + i
    }

    /// The ν modal rates q̇.
    #[inline(always)]
    pub const fn modal_rates(self) -> Range<usize> {
        self.nu + 4..2 * self.nu + 4
    }

    /// The ν + 1 axial rates u = (u₁, q̇) of the mass-matrix system.
    #[inline(always)]
    pub const fn axial_rates(self) -> Range<usize> {
        self.nu + 3..2 * self.nu + 4
    }

    /// In-plane angle rate α̇ [rad/s].
    #[inline(always)]
    pub const fn alpha_rate(self) -> usize {
        2 * self.nu + 4
    }

    /// Out-of-plane angle rate β̇ [rad/s].
    #[inline(always)]
    pub const fn beta_rate(self) -> usize {
        2 * self.nu + 5
    }

    /// Impulse of the in-plane side thruster J₁ = ∫|F₁| dt [N·s].
    #[inline(always)]
    pub const fn impulse_inplane(self) -> usize {
        2 * self.nu + 6
    }

    /// Impulse of the out-of-plane side thruster J₂ = ∫|F₂| dt [N·s].
    #[inline(always)]
    pub const fn impulse_outofplane(self) -> usize {
        2 * self.nu + 7
    }

    /// Impulse of the tether-aligned thruster J_τ = ∫τ dt [N·s].
    #[inline(always)]
    pub const fn impulse_axial(self) -> usize {
        2 * self.nu + 8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every index of 0..dim belongs to exactly one named quantity, for every ν the model
    /// supports: the layout has no gaps and no overlaps.
    #[test]
    fn layout_is_a_partition_of_the_state() {
        for nu in 1..=crate::params::MAX_MODES {
            let s = StateLayout::new(nu);
            let mut seen = vec![0u32; s.dim()];
            let mut mark = |i: usize| seen[i] += 1;
            mark(s.length());
            s.modal_coords().for_each(&mut mark);
            mark(s.alpha());
            mark(s.beta());
            mark(s.reel_rate());
            s.modal_rates().for_each(&mut mark);
            mark(s.alpha_rate());
            mark(s.beta_rate());
            mark(s.impulse_inplane());
            mark(s.impulse_outofplane());
            mark(s.impulse_axial());
            assert!(seen.iter().all(|&c| c == 1), "nu = {nu}: {seen:?}");
            assert_eq!(s.axial_rates().start, s.reel_rate());
            assert_eq!(s.axial_rates().end, s.modal_rates().end);
            assert_eq!(s.modal(nu - 1) + 1, s.alpha());
            assert_eq!(s.modal_rate(0), s.modal_rates().start);
        }
    }
}
