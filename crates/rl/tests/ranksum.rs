//! Rank-sum test against scipy.stats.mannwhitneyu(alternative='greater', use_continuity=True).
//! Fixture made by tools/rl_ranksum_fixture.py (scipy version recorded in the JSON).

use gprl_rl::stats::{mann_whitney_greater, Method};

#[test]
fn matches_scipy_exact_asymptotic_and_auto() {
    let text = include_str!("fixtures/ranksum.json");
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert!(cases.len() >= 30);
    let mut exact_equal_sizes = 0;
    for c in cases {
        let x: Vec<f64> = c["x"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_f64().unwrap())
            .collect();
        let y: Vec<f64> = c["y"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_f64().unwrap())
            .collect();
        let method = match c["method"].as_str().unwrap() {
            "exact" => Method::Exact,
            "asymptotic" => Method::Asymptotic,
            _ => Method::Auto,
        };
        if method == Method::Exact && x.len() == y.len() {
            exact_equal_sizes += 1;
        }
        let r = mann_whitney_greater(&x, &y, method).unwrap();
        let (u, p) = (c["u"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        assert_eq!(r.u, u, "{} {:?}: U", c["name"], method);
        let tol = 1e-12 + 1e-9 * p;
        assert!(
            (r.p_value - p).abs() <= tol,
            "{} {:?}: p = {} vs scipy {}",
            c["name"],
            method,
            r.p_value,
            p
        );
    }
    assert!(exact_equal_sizes >= 3);
}
