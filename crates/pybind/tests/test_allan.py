"""microimu.allan against allantools, the Stable32 tables and the NBS14 sets; its input handling
and its refusals."""

import math
from pathlib import Path

import allantools
import numpy as np
import pytest

import microimu

KINDS = ["adev", "oadev", "mdev", "hdev", "ohdev", "totdev"]


def series(n: int = 20_000, seed: int = 7) -> np.ndarray:
    """White noise plus a small random walk: the noise types of a static gyroscope."""
    rng = np.random.default_rng(seed)
    return rng.normal(size=n) + 0.01 * np.cumsum(rng.normal(size=n))


def common(result: microimu.AllanResult, taus: np.ndarray, rate: float):
    """Row indices into `result` and into an allantools result with the same averaging factor."""
    ours = list(result.m)
    theirs = [int(round(t * rate)) for t in taus]
    shared = [m for m in ours if m in theirs]
    return [ours.index(m) for m in shared], [theirs.index(m) for m in shared]


@pytest.mark.parametrize("data", ["frequency", "phase"])
@pytest.mark.parametrize("kind", KINDS)
def test_equals_allantools_to_1e9(kind: str, data: str) -> None:
    x = series()
    rate = 10.0
    r = microimu.allan(x, rate, taus="octave", deviation=kind, data=data)
    f = getattr(allantools, kind)
    taus, dev, _err, n = f(x, rate=rate, data_type="freq" if data == "frequency" else "phase", taus=r.taus)
    i, j = common(r, taus, rate)
    assert len(i) == len(r.taus) >= 10, (len(i), len(r.taus))
    np.testing.assert_allclose(r.deviation[i], dev[j], rtol=1e-9, atol=0)
    np.testing.assert_array_equal(r.n[i], n[j].astype(np.int64))
    np.testing.assert_allclose(r.taus[i], taus[j], rtol=1e-12)


def test_octave_grid_covers_allantools_octave_grid() -> None:
    x = series()
    r = microimu.allan(x, 10.0, taus="octave")
    taus, dev, _err, _n = allantools.oadev(x, rate=10.0, data_type="freq", taus="octave")
    i, j = common(r, taus, 10.0)
    # allantools runs to longer τ, past the stop ratio that gives ours (and Stable32) a limit.
    assert len(j) == sum(t * 10.0 <= r.m[-1] for t in taus) >= 10
    np.testing.assert_allclose(r.deviation[i], dev[j], rtol=1e-9)
    # τ = 1 s is a grid point at an integer rate, where the white-noise density is read.
    assert 10 in list(r.m)


def test_columns_are_analysed_independently() -> None:
    x = np.stack([series(seed=1), 2 * series(seed=2), series(seed=3) + 5], axis=1)
    r = microimu.allan(x, 100.0, deviation="mdev")
    assert r.deviation.shape == (len(r.taus), 3)
    for k in range(3):
        one = microimu.allan(x[:, k], 100.0, deviation="mdev")
        np.testing.assert_array_equal(r.deviation[:, k], one.deviation)
        np.testing.assert_array_equal(r.lo[:, k], one.lo)
        np.testing.assert_array_equal(r.n[:, k], one.n)
        assert r.noise(k).B == one.noise().B


def read_series(path: Path) -> np.ndarray:
    return np.array(
        [float(l) for l in path.read_text().splitlines() if l.strip() and not l.startswith("#")]
    )


def read_table(path: Path):
    rows = []
    for l in path.read_text().splitlines():
        if l.strip() and not l.lstrip().startswith("#"):
            f = l.split()
            rows.append((int(f[0]), float(f[1]), int(f[2]), int(f[3]), float(f[4]), float(f[5]), float(f[6])))
    return rows


def half_ulp(printed: float, digits: int) -> float:
    e = math.floor(math.log10(abs(printed)))
    return 0.5 * 10 ** (e - (digits - 1)) * (1 + 1e-9)


STABLE32 = [
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_adev_octave.txt", "adev"),
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_oadev_octave.txt", "oadev"),
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_mdev_octave.txt", "mdev"),
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_hdev_octave.txt", "hdev"),
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_ohdev_octave.txt", "ohdev"),
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_totdev_octave.txt", "totdev"),
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_adev.txt", "adev"),
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_oadev.txt", "oadev"),
    ("allantools_phasedat/PHASE.DAT", "phase", 1.0, "allantools_phasedat/phase_dat_mdev.txt", "mdev"),
    ("allantools_pink/pink_frequency.txt", "frequency", 1.0, "allantools_pink/s32_oadev_octave.txt", "oadev"),
    ("allantools_pink/pink_frequency.txt", "frequency", 1 / 42, "allantools_pink/oadev.txt", "oadev"),
    ("allantools_pink/pink_frequency.txt", "frequency", 1 / 42, "allantools_pink/adev.txt", "adev"),
]


@pytest.mark.parametrize("source,data,rate,table,kind", STABLE32, ids=[t[3] for t in STABLE32])
def test_stable32_tables(allan_data: Path, source: str, data: str, rate: float, table: str, kind: str) -> None:
    """Values to Stable32's five printed digits, term counts exact, 68.3 % bounds within 1e-3
    (with Stable32's noise exponent, given as alpha)."""
    x = read_series(allan_data / source)
    rows = read_table(allan_data / table)
    assert len(rows) >= 8
    with_ci = any(r[4] > 0 for r in rows)
    by_alpha: dict[int, list] = {}
    for r in rows:
        by_alpha.setdefault(r[3] if with_ci else 0, []).append(r)
    checked = 0
    for alpha, group in by_alpha.items():
        res = microimu.allan(
            x,
            rate,
            taus=[r[1] for r in group],
            deviation=kind,
            data=data,
            confidence=0.683,
            alpha=alpha if with_ci else None,
        )
        got = {int(m): k for k, m in enumerate(res.m)}
        for m, tau, n, _a, lo, dev, hi in group:
            k = got[m]
            assert res.n[k] == n, (table, m)
            assert abs(res.taus[k] - tau) <= half_ulp(tau, 5), (table, m)
            assert abs(res.deviation[k] - dev) <= half_ulp(dev, 5), (table, m, res.deviation[k], dev)
            if with_ci:
                assert abs(res.lo[k] / lo - 1) < 1e-3, (table, m, res.lo[k], lo)
                assert abs(res.hi[k] / hi - 1) < 1e-3, (table, m, res.hi[k], hi)
            checked += 1
    assert checked == len(rows)


NBS14_1000 = {
    "adev": [(1, 2.922319e-01), (10, 9.965736e-02), (100, 3.897804e-02)],
    "oadev": [(1, 2.922319e-01), (10, 9.159953e-02), (100, 3.241343e-02)],
    "mdev": [(1, 2.922319e-01), (10, 6.172376e-02), (100, 2.170921e-02)],
    "hdev": [(1, 2.943883e-01), (10, 1.052754e-01), (100, 3.910860e-02)],
    "ohdev": [(1, 2.943883e-01), (10, 9.581083e-02), (100, 3.237638e-02)],
    "totdev": [(1, 2.922319e-01), (10, 9.134743e-02), (100, 3.406530e-02)],
}

NBS14_10 = {
    "adev": [(1, 91.22945), (2, 115.8082)],
    "oadev": [(1, 91.22945), (2, 85.95287)],
    "mdev": [(1, 91.22945), (2, 74.78849)],
    "hdev": [(1, 70.80608), (2, 116.7980)],
    "ohdev": [(1, 70.80607), (2, 85.61487)],
    "totdev": [(1, 91.22945), (2, 93.90379)],
}


def nbs14_check(x, data: str, table: dict) -> None:
    for kind, expected in table.items():
        r = microimu.allan(x, 1.0, taus=[m for m, _ in expected], deviation=kind, data=data)
        for m, want in expected:
            got = r.deviation[list(r.m).index(m)]
            # One unit of the 7th digit: the published HDEV/OHDEV at τ = 1 differ in the last one.
            assert abs(got - want) <= 2 * half_ulp(want, 7), (kind, m, got, want)


def test_nbs14_1000_point_to_seven_digits(allan_data: Path) -> None:
    y = read_series(allan_data / "nbs14/nbs14_1000_freq.txt")
    assert len(y) == 1000
    nbs14_check(y, "frequency", NBS14_1000)


def test_nbs14_10_point_phase_and_9_point_frequency(allan_data: Path) -> None:
    x = read_series(allan_data / "nbs14/nbs14_10_phase.txt")
    y = read_series(allan_data / "nbs14/nbs14_9_freq.txt")
    assert (len(x), len(y)) == (10, 9)
    nbs14_check(x, "phase", NBS14_10)
    nbs14_check(y, "frequency", NBS14_10)


def test_noise_parameters_of_white_noise_and_a_random_walk() -> None:
    rate, sigma = 100.0, 2e-3  # Hz, rad/s
    rng = np.random.default_rng(11)
    white = rng.normal(0, sigma, 400_000)
    p = microimu.allan(white, rate).noise()
    # White rate noise: ADEV(τ) = σ/√(rate·τ), so N = ADEV(1 s) = σ/√rate.
    assert p.N == pytest.approx(sigma / math.sqrt(rate), rel=0.03)
    assert p.adev_1s == pytest.approx(sigma / math.sqrt(rate), rel=0.03)
    assert p.B == pytest.approx(p.min_deviation / 0.6643, rel=1e-3)
    assert p.fit is not None and p.fit["N"] == pytest.approx(sigma / math.sqrt(rate), rel=0.05)
    # A rate random walk of density K: increments K·√τ0 per sample; read on the +½ line at 3 s.
    k = 1e-4
    walk = white + np.cumsum(rng.normal(0, k / math.sqrt(rate), white.size))
    q = microimu.allan(walk, rate).noise()
    assert q.K is not None and q.K == pytest.approx(k, rel=0.5)
    assert q.tau_K is not None and q.tau_K > q.tau_B
    # Non-OADEV tables read the parameters from the OADEV curve all the same.
    assert microimu.allan(white, rate, deviation="mdev").noise().N == p.N


def test_any_array_like_is_accepted_and_float64_is_not_required() -> None:
    x = series(4000)
    ref = microimu.allan(x, 50.0)
    for variant in (
        list(x),
        tuple(x),
        np.asfortranarray(np.stack([x, x], axis=1))[:, 0],  # strided column
        np.repeat(x, 2)[::2],  # strided view
    ):
        r = microimu.allan(variant, 50.0)
        np.testing.assert_array_equal(r.deviation, ref.deviation)
    f32 = microimu.allan(x.astype(np.float32), 50.0)
    np.testing.assert_allclose(f32.deviation, ref.deviation, rtol=1e-5)
    ints = microimu.allan(np.arange(1000) % 7, 1.0)
    assert ints.deviation.dtype == np.float64 and np.all(ints.deviation > 0)
    # The input is not modified and results are new arrays.
    before = x.copy()
    r = microimu.allan(x, 50.0)
    np.testing.assert_array_equal(x, before)
    assert r.deviation.dtype == np.float64 and not np.shares_memory(r.deviation, x)


def test_result_attributes() -> None:
    r = microimu.allan(series(), 10.0, deviation="hdev", confidence=0.95)
    assert (r.kind, r.rate, r.confidence, r.data) == ("hdev", 10.0, 0.95, "frequency")
    assert len(r) == len(r.taus) == len(r.m) == len(r.n)
    np.testing.assert_allclose(r.taus, r.m / 10.0)
    finite = ~np.isnan(r.lo)
    assert finite.sum() >= len(r) - 2
    assert np.all(r.lo[finite] < r.deviation[finite]) and np.all(r.deviation[finite] < r.hi[finite])
    assert np.all(np.isfinite(r.alpha[finite])) and np.all(r.edf[finite] > 0)
    assert "hdev" in repr(r) and "N=" in repr(r.noise())


def test_without_bounds_the_deviations_are_the_same() -> None:
    x = series()
    full = microimu.allan(x, 10.0)
    bare = microimu.allan(x, 10.0, confidence=None)
    np.testing.assert_array_equal(bare.deviation, full.deviation)
    np.testing.assert_array_equal(bare.n, full.n)
    assert np.isnan(bare.lo).all() and np.isnan(bare.hi).all() and np.isnan(bare.alpha).all()
    assert bare.confidence is None and bare.noise().N == full.noise().N


def error_of(call, *args, **kwargs) -> str:
    with pytest.raises(microimu.Error) as e:
        call(*args, **kwargs)
    assert isinstance(e.value, ValueError)
    text = str(e.value)
    assert "panicked" not in text and "src/" not in text
    return text


def test_bad_input_is_refused_with_the_argument_named() -> None:
    x = series(1000)
    bad = x.copy()
    bad[123] = np.nan
    assert "sample 123" in error_of(microimu.allan, bad, 1.0)
    two = np.stack([x, bad], axis=1)
    assert "x[:, 1]" in error_of(microimu.allan, two, 1.0)
    inf = x.copy()
    inf[5] = np.inf
    assert "sample 5" in error_of(microimu.allan, inf, 1.0)
    assert "3 dimensions" in error_of(microimu.allan, np.zeros((4, 4, 4)), 1.0)
    assert "x:" in error_of(microimu.allan, ["a", "b"], 1.0)
    assert "x:" in error_of(microimu.allan, [], 1.0)
    assert "x:" in error_of(microimu.allan, [1.0], 1.0)
    for rate in (0.0, -1.0, float("nan"), float("inf")):
        assert "rate" in error_of(microimu.allan, x, rate)
    assert "deviation" in error_of(microimu.allan, x, 1.0, deviation="allan")
    assert "data" in error_of(microimu.allan, x, 1.0, data="angle")
    for c in (0.0, 1.0, 1.5, float("nan")):
        assert "confidence" in error_of(microimu.allan, x, 1.0, confidence=c)
    assert "taus" in error_of(microimu.allan, x, 1.0, taus="weekly")
    assert "taus" in error_of(microimu.allan, x, 1.0, taus="0/decade")
    assert "taus[1]" in error_of(microimu.allan, x, 1.0, taus=[1.0, -2.0])
    assert "taus" in error_of(microimu.allan, x, 1.0, taus=[])
    assert "taus" in error_of(microimu.allan, x, 1.0, taus=[[1.0]])
    assert "too short" in error_of(microimu.allan, x, 1.0, taus=[1e6])
    assert "alpha" in error_of(microimu.allan, x, 1.0, alpha=3)
    assert "confidence level" in error_of(microimu.allan, x, 1.0, confidence=None, alpha=0)
    assert "column 3" in error_of(microimu.allan(x, 1.0).noise, 3)
    # A wrong Python type is a TypeError, as for any Python function.
    with pytest.raises(TypeError):
        microimu.allan(x, "fast")
