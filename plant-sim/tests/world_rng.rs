//! The deterministic PRNG: reference vectors, uniformity and the Gaussian moments.

use plant_sim::Xoshiro256StarStar;
use plant_sim::rng::splitmix64;

#[test]
fn matches_the_reference_implementations() {
    // xoshiro256** from state {1, 2, 3, 4}: the first outputs of the authors' C code.
    let mut r = Xoshiro256StarStar::from_state([1, 2, 3, 4]);
    let got: Vec<u64> = (0..4).map(|_| r.next_u64()).collect();
    assert_eq!(got, [11520, 0, 1_509_978_240, 1_215_971_899_390_074_240]);
    // splitmix64 from 0.
    let mut s = 0;
    assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
    assert_eq!(splitmix64(&mut s), 0x6E78_9E6A_A1B9_65F4);
}

#[test]
fn same_seed_same_sequence_and_different_seeds_differ() {
    let run = |seed| {
        let mut r = Xoshiro256StarStar::seed_from_u64(seed);
        (0..1000)
            .map(|_| r.standard_normal().to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn uniform_and_normal_moments() {
    let mut r = Xoshiro256StarStar::seed_from_u64(2024);
    let n = 200_000;
    let u: Vec<f64> = (0..n).map(|_| r.next_f64()).collect();
    assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
    let mean_u = u.iter().sum::<f64>() / n as f64;
    // Var of a uniform is 1/12: 5 sigma of the mean.
    assert!((mean_u - 0.5).abs() < 5.0 * (1.0f64 / 12.0 / n as f64).sqrt());
    let z: Vec<f64> = (0..n).map(|_| r.standard_normal()).collect();
    let mean = z.iter().sum::<f64>() / n as f64;
    let var = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    assert!(mean.abs() < 5.0 / (n as f64).sqrt(), "mean = {mean}");
    // Var of the sample variance of a normal is 2/(n-1).
    assert!(
        (var - 1.0).abs() < 5.0 * (2.0 / (n - 1) as f64).sqrt(),
        "var = {var}"
    );
    // Tails: P(|z| > 3) = 0.0027.
    let tail = z.iter().filter(|x| x.abs() > 3.0).count() as f64 / n as f64;
    assert!((tail - 0.0027).abs() < 0.0007, "tail = {tail}");
}
