//! The paper's discrete-time consensus update,
//! `x_i(t+1) = x_i(t) + eps * sum_{j in N_i} (x_j(t) - x_i(t))`.
//!
//! Convergence to the average holds on a connected graph when
//! `0 < eps < 1 / d_max` (the paper's condition); [`step_size_is_stable`]
//! checks it.

/// Whether `eps` satisfies the paper's condition `0 < eps < 1 / d_max`.
pub fn step_size_is_stable(eps: f64, max_degree: usize) -> bool {
    eps > 0.0 && (max_degree == 0 || eps < 1.0 / max_degree as f64)
}

/// One synchronous consensus update of every node. `neighbours[i]` lists the
/// nodes `i` hears from; every new value is computed from the old ones.
pub fn consensus_step(x: &[f64], neighbours: &[Vec<usize>], eps: f64) -> Vec<f64> {
    x.iter()
        .zip(neighbours)
        .map(|(&xi, ns)| xi + eps * ns.iter().map(|&j| x[j] - xi).sum::<f64>())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(n: usize) -> Vec<Vec<usize>> {
        (0..n)
            .map(|i| {
                let mut v = Vec::new();
                if i > 0 {
                    v.push(i - 1);
                }
                if i + 1 < n {
                    v.push(i + 1);
                }
                v
            })
            .collect()
    }

    #[test]
    fn converges_to_average_below_bound() {
        let g = path(6);
        assert!(step_size_is_stable(0.45, 2));
        let mut x = vec![0.0, 1.0, 5.0, 2.0, 9.0, 1.0];
        let avg = x.iter().sum::<f64>() / 6.0;
        for _ in 0..2000 {
            x = consensus_step(&x, &g, 0.45);
        }
        assert!(x.iter().all(|v| (v - avg).abs() < 1e-9), "{x:?}");
    }

    #[test]
    fn diverges_well_above_bound() {
        // eps = 1.2 > 1 / d_max = 0.5: the alternating mode grows.
        let g = path(6);
        assert!(!step_size_is_stable(1.2, 2));
        let mut x = vec![0.0, 1.0, 5.0, 2.0, 9.0, 1.0];
        for _ in 0..200 {
            x = consensus_step(&x, &g, 1.2);
        }
        assert!(x.iter().any(|v| v.abs() > 1e6));
    }
}
