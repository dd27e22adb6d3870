//! The angular Fourier spectrum of a real periodic signal sampled at N equally spaced
//! azimuths φ_k = 2πk/N, by a direct DFT (N ≈ 4M points for modes 0..M: cheap at
//! these sizes, and no FFT crate is needed).
//!
//! With c_m = (1/N) Σ_k f_k e^{−imφ_k}, the *amplitude* of mode m is a_0 = |c_0| and
//! a_m = 2|c_m| for 0 < m < N/2, so f = A cos(mφ + δ) has a_m = A exactly, and the RMS
//! over φ of the part of f made of modes m ≥ m₀ is sqrt(Σ_{m ≥ m₀} a_m² / 2).

use std::f64::consts::PI;

/// Amplitudes a_0..=a_M of `samples` (module doc); needs M < N/2.
pub fn amplitudes(samples: &[f64], max_mode: usize) -> Vec<f64> {
    let n = samples.len();
    assert!(
        2 * max_mode < n,
        "modes up to {max_mode} need more than {} samples",
        2 * max_mode
    );
    (0..=max_mode)
        .map(|m| {
            let (mut re, mut im) = (0.0, 0.0);
            for (k, &f) in samples.iter().enumerate() {
                // (m k) mod n keeps the angle small, so the phase stays accurate.
                let angle = 2.0 * PI * ((m * k) % n) as f64 / n as f64;
                re += f * angle.cos();
                im -= f * angle.sin();
            }
            let c = re.hypot(im) / n as f64;
            if m == 0 {
                c
            } else {
                2.0 * c
            }
        })
        .collect()
}

/// RMS over φ of the modes `from..` of a spectrum of amplitudes (module doc).
pub fn rms_from(amplitudes: &[f64], from: usize) -> f64 {
    (amplitudes.iter().skip(from).map(|a| a * a).sum::<f64>() / 2.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cosine_has_its_amplitude_in_its_mode_only() {
        let n = 64;
        let f: Vec<f64> = (0..n)
            .map(|k| {
                let phi = 2.0 * PI * k as f64 / n as f64;
                0.3 + 1.5 * (12.0 * phi + 0.4).cos() + 0.2 * (3.0 * phi).sin()
            })
            .collect();
        let a = amplitudes(&f, 15);
        assert!((a[0] - 0.3).abs() < 1e-12);
        assert!((a[12] - 1.5).abs() < 1e-12);
        assert!((a[3] - 0.2).abs() < 1e-12);
        for m in [1, 2, 4, 11, 13, 15] {
            assert!(a[m] < 1e-12, "a_{m} = {}", a[m]);
        }
        let rms = (1.5f64.powi(2) / 2.0 + 0.2f64.powi(2) / 2.0).sqrt();
        assert!((rms_from(&a, 3) - rms).abs() < 1e-12);
    }
}
