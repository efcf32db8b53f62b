"""The altitude-varying density perturbation (tether_env.physics.density_perturbation and the
atmosphere kernel): the fitted model's statistics against the 200 Mars-GRAM profiles (the
acceptance), the kernel's interpolation against numpy, a GRAM profile flown exactly, and a zero
perturbation leaving every model's flight bit for bit as it was."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tether_env.physics import atmosphere as atm_mod
from tether_env.physics import density_perturbation as dp
from tether_env.physics import lumped as lm
from tether_env.scenario import ScenarioError, load_scenario
from tether_env.simulate import make_model, simulate

#: the original data (../shared/data/mars-gram next to the checkout), where present
SHARED = Path(__file__).resolve().parents[3] / "shared" / "data" / "mars-gram"
TABLES = Path(__file__).resolve().parents[2] / "configs" / "atmospheres"
R_MARS = load_scenario("control_benchmark").planet.radius_m


@pytest.fixture(scope="module")
def profiles():
    return dp.load_profiles()


@pytest.fixture(scope="module")
def samples():
    """2000 draws of the shipped fitted model (a fixed seed: the test is deterministic)."""
    return dp.fitted_model().sample(np.random.default_rng(20261215), 2000)


# --- the fitted model's statistics ---------------------------------
def test_model_sigma_by_altitude_matches_the_profiles(profiles, samples):
    """sigma of ln(rho / rho_mean) within 10 % of the profiles' at every km from 60 to 110 km."""
    h_km = profiles.altitude_m / 1e3
    s_prof = dp.sigma_by_altitude(profiles.ln_perturbation)
    s_model = dp.sigma_by_altitude(samples)
    sel = (h_km >= 60.0) & (h_km <= 110.0)
    rel = s_model[sel] / s_prof[sel] - 1.0
    assert np.abs(rel).max() < 0.10, dict(zip(h_km[sel], np.round(rel, 3), strict=True))


@pytest.mark.parametrize("band_km", [(60.0, 110.0), (60.0, 80.0), (70.0, 90.0), (80.0, 100.0), (90.0, 110.0)])
@pytest.mark.parametrize("lag_km", [5, 10])
def test_model_vertical_correlation_matches_the_profiles(profiles, samples, lag_km, band_km):
    """Correlation of ln-perturbations lag_km apart (mean over the band's pairs) within 0.1."""
    c_prof = dp.mean_correlation(profiles.ln_perturbation, profiles.altitude_m, lag_km, band_km)
    c_model = dp.mean_correlation(samples, profiles.altitude_m, lag_km, band_km)
    assert abs(c_model - c_prof) < 0.1, (c_prof, c_model)


def test_model_correlation_is_its_kernel(samples, profiles):
    """The AR(1) sampler has the correlation it claims, exp(-lag / ell), and unit-free sigma."""
    model = dp.fitted_model()
    for lag in (1, 5, 10, 20):
        c = dp.mean_correlation(samples, profiles.altitude_m, lag, (-5.0, 150.0))
        assert c == pytest.approx(float(model.correlation(lag * 1e3)), abs=0.03)
    assert np.allclose(samples.mean(axis=0), 0.0, atol=4.0 * model.sigma / np.sqrt(len(samples)) + 1e-12)


def test_shipped_fit_is_the_fit_of_the_shipped_data(profiles):
    """One source: gauss_markov_fit.json is what fit() derives from lat00n_profiles.npz."""
    shipped, refit = dp.fitted_model(), dp.fit(profiles)
    np.testing.assert_allclose(refit.sigma, shipped.sigma, rtol=1e-12)
    np.testing.assert_allclose(refit.altitude_m, shipped.altitude_m, rtol=0, atol=1e-6)
    assert refit.correlation_length_m == pytest.approx(shipped.correlation_length_m, rel=1e-9)
    assert 5e3 < shipped.correlation_length_m < 15e3


def test_sampler_is_deterministic_for_a_seed():
    m = dp.fitted_model()
    a = m.sample(np.random.default_rng(3))
    assert np.array_equal(a, m.sample(np.random.default_rng(3)))
    assert not np.array_equal(a, m.sample(np.random.default_rng(4)))
    assert np.array_equal(dp.gauss_markov_perturbation(3)[1], a)
    assert m.sample(np.random.default_rng(3), 5).shape == (5, a.shape[0])


# --- the shipped data -------------------------------------------------------------------------------
def test_shipped_profiles(profiles):
    assert profiles.total_density_kg_m3.shape == (dp.N_PROFILES, 156)
    assert profiles.altitude_m[0] == -5e3 and profiles.altitude_m[-1] == 150e3
    assert np.all(np.diff(profiles.altitude_m) == 1e3)
    assert dp.PROFILES_FILE.stat().st_size < 1_000_000


@pytest.mark.skipif(not (SHARED / "LAT00N.txt").is_file(), reason="original Mars-GRAM output not present")
def test_shipped_data_regenerate_from_the_original(tmp_path, profiles):
    """lat00n_profiles.npz holds exactly the numbers printed in LAT00N.txt; the tables are the files'."""
    orig = dp.read_gram_output(SHARED / "LAT00N.txt")
    for a, b in zip(orig, profiles, strict=True):
        assert np.array_equal(a, b)
    out = dp.extract_profiles(SHARED / "LAT00N.txt", tmp_path / "p.npz")
    for a, b in zip(dp.load_profiles(out), profiles, strict=True):
        assert np.array_equal(a, b)
    avg = np.loadtxt(SHARED / "mars-gram-avg.dat", comments="#")
    r, lr = atm_mod.read_table(TABLES / dp.MEAN_TABLE, R_MARS)
    np.testing.assert_allclose(np.exp(lr), avg[:, 3], rtol=1e-12)
    np.testing.assert_allclose(r - R_MARS, avg[:, 0], atol=1e-6)
    r, lr = atm_mod.read_table(TABLES / dp.LAT00N_MEAN_TABLE, R_MARS)
    np.testing.assert_allclose(np.exp(lr), profiles.mean_density_kg_m3, rtol=1e-12)


# --- the kernel ---------------------------------------------------------------------------------------
def _atm(**ov):
    scn = load_scenario("control_benchmark", ov)
    return atm_mod.from_config(scn.atmosphere, scn.planet)


GRAM_MEAN = {"atmosphere.kind": "table", "atmosphere.table_file": dp.MEAN_TABLE}
LAT00N_MEAN = {"atmosphere.kind": "table", "atmosphere.table_file": dp.LAT00N_MEAN_TABLE}


@pytest.mark.parametrize("k", [0, 17, 199])
def test_gram_profile_k_is_flown_at_the_table_altitudes(k, profiles):
    """perturbation: gram, profile k on the Mars-GRAM mean table multiplies it by DENSTOT_k / DENSAV
    at the profile's altitudes; on the profiles' own mean (DENSAV) it is DENSTOT_k itself."""
    r = R_MARS + profiles.altitude_m
    ratio = profiles.total_density_kg_m3[k] / profiles.mean_density_kg_m3
    pert = {"atmosphere.perturbation": "gram", "atmosphere.gram_profile": k}
    base, flown = _atm(**GRAM_MEAN), _atm(**GRAM_MEAN, **pert)
    got = np.array([atm_mod.density(x, flown) / atm_mod.density(x, base) for x in r])
    np.testing.assert_allclose(got, ratio, rtol=1e-12)
    own = _atm(**LAT00N_MEAN, **pert)
    np.testing.assert_allclose([atm_mod.density(x, own) for x in r], profiles.total_density_kg_m3[k], rtol=1e-12)


@pytest.mark.parametrize("law", [{}, GRAM_MEAN])
@pytest.mark.parametrize("pert", [{"atmosphere.perturbation": "gauss_markov", "atmosphere.perturbation_seed": 11},
                                  {"atmosphere.perturbation": "gram", "atmosphere.gram_profile": 42,
                                   "atmosphere.perturbation_scale": 1.7},
                                  {}])
def test_kernel_density_equals_numpy_reference(law, pert):
    """The compiled density (and the lumped model's vectorised one) is the bare law times
    exp(np.interp(h, grid, delta)), nearest end outside the grid, to round-off."""
    atm = _atm(**law, **pert)
    bare = _atm(**law)
    rng = np.random.default_rng(0)
    r = np.concatenate([R_MARS + rng.uniform(-20e3, 200e3, 500), [R_MARS - 5e3, R_MARS + 150e3, R_MARS + 1e6]])
    kernel = np.array([atm_mod.density(x, atm) for x in r])
    if pert:
        grid = R_MARS + dp.load_profiles().altitude_m
        assert atm.pert_delta.shape == grid.shape
        delta = np.interp(r, grid, atm.pert_delta)
    else:
        assert atm.pert_delta.shape == (0,)
        delta = np.zeros_like(r)
    ref = np.array([atm_mod.density(x, bare) for x in r]) * np.exp(delta)
    np.testing.assert_allclose(kernel, ref, rtol=1e-13)
    np.testing.assert_allclose(lm._density_numpy(r, atm), kernel, rtol=1e-13)
    # outside the grid: the nearest end's delta
    d = atm.pert_delta
    if pert:
        lo, hi = R_MARS - 50e3, R_MARS + 400e3
        assert atm_mod.density(lo, atm) == pytest.approx(atm_mod.density(lo, bare) * np.exp(d[0]), rel=1e-14)
        assert atm_mod.density(hi, atm) == pytest.approx(atm_mod.density(hi, bare) * np.exp(d[-1]), rel=1e-14)
        assert np.isnan(atm_mod.density(np.nan, atm))


@pytest.mark.parametrize("kind", ["dumbbell", "lumped"])
def test_zero_perturbation_flies_bit_for_bit_as_none(kind):
    """delta = 0 (any profile at perturbation_scale 0) multiplies the density by exp(0) = 1 exactly:
    the whole pass is bit-identical to no perturbation; a real profile changes it."""
    base = load_scenario("control_benchmark", {"model.kind": kind, "run.max_time_s": 420.0})
    ref = simulate(base)
    for pert in ({"atmosphere.perturbation": "gram", "atmosphere.gram_profile": 9},
                 {"atmosphere.perturbation": "gauss_markov", "atmosphere.perturbation_seed": 9}):
        zero = simulate(base.replace(**pert, **{"atmosphere.perturbation_scale": 0.0}))
        assert make_model(zero.scenario).atm.pert_delta.shape == (156,)
        assert np.array_equal(zero.final_state, ref.final_state)
        for key in ref.series:
            assert np.array_equal(np.asarray(zero.series[key]), np.asarray(ref.series[key]), equal_nan=True), key
    flown = simulate(base.replace(**{"atmosphere.perturbation": "gram", "atmosphere.gram_profile": 9}))
    assert not np.array_equal(flown.final_state, ref.final_state)


# --- scenario keys ------------------------------------------------------------------------------------
@pytest.mark.parametrize("key,value,match", [
    ("atmosphere.perturbation", "lognormal", "atmosphere.perturbation.*'none', 'gram', 'gauss_markov'"),
    ("atmosphere.gram_profile", 200, "atmosphere.gram_profile.*>= 0 and <= 199"),
    ("atmosphere.gram_profile", 2.5, "atmosphere.gram_profile.*not an integer"),
    ("atmosphere.perturbation_seed", -1, "atmosphere.perturbation_seed.*>= 0 and <= 4294967295"),
    ("atmosphere.perturbation_scale", -0.1, "atmosphere.perturbation_scale.*>= 0 and <= 10"),
])
def test_perturbation_keys_are_validated(key, value, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario("control_benchmark", {key: value})


def test_perturbation_grid_must_be_uniform():
    with pytest.raises(ValueError, match="uniform"):
        atm_mod.perturbation_grid(np.array([0.0, 1e3, 3e3]), np.zeros(3), R_MARS)
    with pytest.raises(ValueError, match="gram profile"):
        dp.gram_perturbation(dp.N_PROFILES)


@pytest.mark.parametrize("table", [dp.MEAN_TABLE, dp.LAT00N_MEAN_TABLE])
def test_gram_mean_tables_fly_as_table_atmospheres(table):
    """The shipped Mars-GRAM means are atmosphere.kind: table files a scenario can name; a pass on
    them (and on them with a profile) completes with a named outcome."""
    ov = {"model.kind": "dumbbell", "atmosphere.kind": "table", "atmosphere.table_file": table}
    for extra in ({}, {"atmosphere.perturbation": "gram", "atmosphere.gram_profile": 1}):
        res = simulate(load_scenario("control_benchmark", {**ov, **extra}))
        assert res.summary["outcome"] in ("captured", "escaped", "tether_snapped", "tether_melted", "impact")
        assert np.all(np.isfinite(res.final_state))
