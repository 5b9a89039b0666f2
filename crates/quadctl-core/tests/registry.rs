//! The registry (`for_each_law!`): every entry's params type builds its law with its `kind`,
//! its placed gains are valid, and a bad gain is refused by its field's name.

use quadctl_core::baseline::placed;
use quadctl_core::nalgebra::SMatrix;
use quadctl_core::ofb::XIAN2015_VBAR;
use quadctl_core::registry::{self, LawParams};

/// The paper's vehicle (86).
const M: f64 = 2.0;
const J: [f64; 3] = [1.25, 1.25, 2.5];

/// `(kind, the law built from the entry's params, or the error)` for each entry, in table
/// order: the placed gains for a baseline, the paper's gains for the paper's law.
macro_rules! built {
    (
        []
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $pv:ident,
            $cv:ident, [$($place:ident)?], $sum:literal)),*]
        [$(($fv:ident, $fkind:literal, $flaw:ident, $fparams:ident, $fcv:ident,
            [$fplace:ident], $fsum:literal)),*]
    ) => {
        vec![
            $((
                $kind,
                <registry::$params<f64> as LawParams<f64>>::KIND,
                params!($params $(, $place)?).build().map(|l| {
                    let _: registry::$law<f64> = l;
                }),
            ),)*
            $((
                $fkind,
                <registry::$fparams<f64> as LawParams<f64>>::KIND,
                placed::$fplace(M, J).build().map(|l| {
                    let _: registry::$flaw<f64> = l;
                }),
            ),)*
        ]
    };
}

macro_rules! params {
    ($params:ident, $place:ident) => {
        placed::$place(M, J)
    };
    ($params:ident) => {
        registry::$params::paper(SMatrix::from_fn(|i, k| XIAN2015_VBAR[i][k]))
    };
}

#[test]
fn every_entry_builds_its_law_with_its_kind() {
    let built = quadctl_core::for_each_law!(built!);
    assert_eq!(built.len(), 6);
    for (kind, params_kind, law) in &built {
        assert_eq!(kind, params_kind, "LawParams::KIND of `{kind}`");
        assert!(law.is_ok(), "`{kind}`: {law:?}");
    }
    let mut kinds: Vec<_> = built.iter().map(|b| b.0).collect();
    kinds.sort_unstable();
    kinds.dedup();
    assert_eq!(kinds.len(), 6, "kinds are distinct");
}

#[test]
fn a_bad_gain_is_refused_by_its_field() {
    let mut p = placed::geometric_for(M, J);
    p.k_r_nm.y = -1.0;
    let err = p.build().unwrap_err();
    assert_eq!(err.field, "k_r_nm[1]");
    let mut p = placed::se3_for(M, J);
    p.mass_estimate_kg = f64::NAN;
    assert_eq!(p.build().unwrap_err().field, "mass_estimate_kg");
}
