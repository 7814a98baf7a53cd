//! Exact Shapley (and Owen) values by enumerating every coalition.

use super::{Attribution, Explainer, Groups, Model, Players, RowValues};
use crate::bail;
use crate::error::Result;

/// The most players [`Explainer::exact`] enumerates (`2^20` coalitions, each over the whole background).
pub const MAX_EXACT_PLAYERS: usize = 20;

/// The most coalitions [`Explainer::exact`] evaluates for Owen values.
pub const MAX_EXACT_COALITIONS: usize = 1 << 22;

/// The Shapley weights `s! (p-s-1)! / p! = 1 / (p C(p-1, s))` for `s = 0..p`.
pub(super) fn shapley_weights(p: usize) -> Vec<f64> {
    let mut binom = 1.0;
    (0..p)
        .map(|s| {
            let w = 1.0 / (p as f64 * binom);
            binom = binom * (p - 1 - s) as f64 / (s + 1) as f64;
            w
        })
        .collect()
}

/// The Shapley values `[player][output]` of the `p`-player game given by the table `v[mask][output]`.
fn shapley_from_table(v: &[f64], p: usize, k: usize) -> Vec<f64> {
    let w = shapley_weights(p);
    let mut phi = vec![0.0; p * k];
    for s in 0..(1usize << p) {
        let ws = w.get(s.count_ones() as usize).copied().unwrap_or(0.0);
        for (j, phi_j) in phi.chunks_mut(k).enumerate() {
            let bit = 1usize << j;
            if s & bit != 0 {
                continue;
            }
            let (with, without) = (&v[(s | bit) * k..][..k], &v[s * k..][..k]);
            for ((f, a), b) in phi_j.iter_mut().zip(with).zip(without) {
                *f += ws * (a - b);
            }
        }
    }
    phi
}

impl<M: Model + ?Sized> Explainer<'_, M> {
    /// Exact values by enumerating every coalition of the players (at most [`MAX_EXACT_PLAYERS`]), for
    /// every row of `x` (`rows * inputs` values). Costs `2^M - 2` coalitions times the background rows
    /// per explained row. For [`Players::Owen`] the coalitions are those of the groups, plus, for each
    /// group, every part of that group joined to every coalition of the other groups.
    pub fn exact(&self, x: &[f32]) -> Result<Attribution> {
        match &self.players {
            Players::Owen(g) => self.exact_owen(x, g),
            _ => self.exact_shapley(x),
        }
    }

    fn exact_shapley(&self, x: &[f32]) -> Result<Attribution> {
        let units = self.units();
        let p = units.len();
        if p > MAX_EXACT_PLAYERS {
            bail!(
                "exact Shapley values of {p} players need 2^{p} coalitions; at most {MAX_EXACT_PLAYERS} players (use groups, kernel or permutation)"
            );
        }
        let k = self.outputs;
        let nb = self.background.rows();
        self.explain_rows(x, "exact", |_, xr, fx| {
            let v = self.game_table(xr, fx, &units)?;
            Ok(RowValues {
                values: shapley_from_table(&v, p, k),
                std_err: None,
                evaluations: (((1u64 << p) - 2) * nb as u64),
            })
        })
    }

    /// `v(S)` for every coalition of the players with feature sets `units`, `[mask][output]`; the empty
    /// and the full coalition are `E f` and `f(x)` without evaluation.
    fn game_table(&self, x: &[f32], f_x: &[f64], units: &[Vec<usize>]) -> Result<Vec<f64>> {
        let k = self.outputs;
        let n = 1usize << units.len();
        let inner = self.coalition_values(x, n.saturating_sub(2), |c, mask| {
            set_units(c + 1, units, mask);
        })?;
        let mut v = Vec::with_capacity(n * k);
        v.extend_from_slice(&self.expected);
        v.extend_from_slice(&inner);
        v.extend_from_slice(f_x);
        Ok(v)
    }

    fn exact_owen(&self, x: &[f32], groups: &Groups) -> Result<Attribution> {
        let m = groups.len();
        let members = groups.members();
        if m > MAX_EXACT_PLAYERS {
            bail!("exact Owen values of {m} groups need 2^{m} coalitions; at most {MAX_EXACT_PLAYERS} groups");
        }
        let half = 1usize << (m - 1);
        let coalitions = members
            .iter()
            .filter(|g| g.len() > 1)
            .map(|g| half.saturating_mul((1usize << g.len().min(63)) - 2))
            .fold((1usize << m) - 2, usize::saturating_add);
        if coalitions > MAX_EXACT_COALITIONS {
            bail!("exact Owen values of these groups need {coalitions} coalitions; at most {MAX_EXACT_COALITIONS} (use permutation sampling)");
        }
        let k = self.outputs;
        let d = self.inputs();
        let nb = self.background.rows();
        let wq = shapley_weights(m);
        self.explain_rows(x, "exact", |_, xr, fx| {
            let q = self.game_table(xr, fx, members)?;
            let mut phi = vec![0.0; d * k];
            for (g, mem) in members.iter().enumerate() {
                let others: Vec<usize> = (0..m).filter(|&h| h != g).collect();
                // The coalition of groups (as a mask over all groups) for a mask over the others.
                let quotient = |t: usize| -> usize {
                    others
                        .iter()
                        .enumerate()
                        .filter(|(b, _)| t >> b & 1 == 1)
                        .map(|(_, &h)| 1usize << h)
                        .sum()
                };
                let ng = mem.len();
                let parts = 1usize << ng;
                let inner = if ng > 1 {
                    self.coalition_values(xr, half * (parts - 2), |c, mask| {
                        let (t, s) = (c / (parts - 2), c % (parts - 2) + 1);
                        for (b, &h) in others.iter().enumerate() {
                            if t >> b & 1 == 1 {
                                for &f in &members[h] {
                                    mask[f] = true;
                                }
                            }
                        }
                        for (a, &f) in mem.iter().enumerate() {
                            mask[f] = s >> a & 1 == 1;
                        }
                    })?
                } else {
                    Vec::new()
                };
                let mut table = vec![0.0; parts * k];
                for t in 0..half {
                    let qt = quotient(t);
                    table[..k].copy_from_slice(&q[qt * k..][..k]);
                    table[(parts - 1) * k..].copy_from_slice(&q[(qt | 1 << g) * k..][..k]);
                    if ng > 1 {
                        table[k..(parts - 1) * k]
                            .copy_from_slice(&inner[t * (parts - 2) * k..][..(parts - 2) * k]);
                    }
                    let within = shapley_from_table(&table, ng, k);
                    let w = wq[t.count_ones() as usize];
                    for (&f, val) in mem.iter().zip(within.chunks(k)) {
                        for (p, v) in phi[f * k..(f + 1) * k].iter_mut().zip(val) {
                            *p += w * v;
                        }
                    }
                }
            }
            Ok(RowValues {
                values: phi,
                std_err: None,
                evaluations: coalitions as u64 * nb as u64,
            })
        })
    }
}

/// Set the features of the players in `coalition` (a bit mask over `units`).
fn set_units(coalition: usize, units: &[Vec<usize>], mask: &mut [bool]) {
    for (j, u) in units.iter().enumerate() {
        if coalition >> j & 1 == 1 {
            for &f in u {
                mask[f] = true;
            }
        }
    }
}
