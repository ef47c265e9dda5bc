"""sEMG chain, MVC calibration and stiffness, measured on synthesized signals."""

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import InvalidParameterError, SignalError
from app.io import parse_semg_csv, read_calibration, read_semg
from app.semg import (
    Calibration,
    EmgChain,
    EmgChainConfig,
    calibrate,
    calibration_recording,
    envelope,
    semg_for_stiffness,
    stiffness_at,
    stiffness_from_semg,
)
from app.semg.calibration import stiffness as stiffness_of_envelope

RATE = 1000.0
RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"


def _settled_gain(freq: float, amplitude: float = 1.0, seconds: float = 6.0, config=None) -> float:
    """Envelope at the end of a long sine, relative to the sine's RMS A / sqrt(2)."""
    config = config or EmgChainConfig()
    t = np.arange(0, seconds, 1 / config.rate_hz)
    x = amplitude * np.sin(2 * np.pi * freq * t)[:, None]
    return envelope(x, config, alignment="causal")[-1, 0] / (amplitude / np.sqrt(2))


def _db(gain: float) -> float:
    return 20 * np.log10(max(gain, 1e-300))


def test_notch_attenuates_mains_by_40_db():
    """A 50 Hz sine comes out at least 40 dB lower (and 60 Hz with the 60 Hz notch)."""
    assert _db(_settled_gain(50.0)) <= -40
    assert _db(_settled_gain(60.0, config=EmgChainConfig(mains_hz=60.0))) <= -40


def test_highpass_attenuates_5_hz_by_20_db():
    """Baseline-band content at 5 Hz is attenuated by at least 20 dB."""
    assert _db(_settled_gain(5.0, seconds=10.0)) <= -20


@pytest.mark.parametrize("freq", [60.0, 80.0, 100.0, 150.0, 200.0, 300.0, 400.0])
def test_emg_band_passes_within_1_db(freq):
    """60-400 Hz passes within +-1 dB."""
    assert abs(_db(_settled_gain(freq))) <= 1.0


@pytest.mark.parametrize("amplitude", [0.5, 3.0, 120.0])
def test_rms_of_a_sine_settles_at_a_over_sqrt2(amplitude):
    """The 200 ms RMS of A sin(2 pi 125 t) is A / sqrt(2)."""
    assert _settled_gain(125.0, amplitude) == pytest.approx(1.0, abs=2e-3)


def test_envelope_follows_a_known_amplitude_modulation():
    """For a slowly modulated carrier the envelope is the modulation / sqrt(2), lagging half a window."""
    t = np.arange(0, 8, 1 / RATE)
    amplitude = 1.0 + 0.5 * np.sin(2 * np.pi * 0.4 * t)
    x = (amplitude * np.sin(2 * np.pi * 150 * t))[:, None]
    env = envelope(x, EmgChainConfig(), alignment="causal")[:, 0]
    expected = np.sqrt(np.convolve(amplitude**2 / 2, np.ones(200) / 200, "full")[: len(t)])
    settled = t > 1.0
    np.testing.assert_allclose(env[settled], expected[settled], rtol=0.02)


@given(st.lists(st.integers(1, 700), min_size=1, max_size=12), st.integers(1, 4))
@settings(max_examples=25, deadline=None)
def test_chunked_processing_equals_whole(chunks, channels):
    """Any chunking gives the whole-recording envelope to 1e-12, with one output per input sample."""
    x = np.random.default_rng(len(chunks)).normal(size=(sum(chunks), channels)) * 50
    whole = envelope(x, EmgChainConfig(), alignment="causal")
    chain = EmgChain(EmgChainConfig(), channels)
    parts, start = [], 0
    for size in chunks:
        parts.append(chain.process(x[start : start + size]))
        start += size
    chunked = np.vstack(parts)
    assert chunked.shape == x.shape
    np.testing.assert_allclose(chunked, whole, rtol=0, atol=1e-12 * max(1.0, np.abs(whole).max()))


def test_centred_envelope_follows_the_modulation_without_lag():
    """Offline (centred) the envelope is the modulation / sqrt(2) averaged over the window centred on each sample."""
    t = np.arange(0, 8, 1 / RATE)
    amplitude = 1.0 + 0.5 * np.sin(2 * np.pi * 0.4 * t)
    x = (amplitude * np.sin(2 * np.pi * 150 * t))[:, None]
    env = envelope(x, EmgChainConfig())[:, 0]
    power = amplitude**2 / 2
    expected = np.sqrt([power[max(0, k - 99) : k + 101].mean() for k in range(len(t))])
    inside = (t > 1.0) & (t < 7.0)
    np.testing.assert_allclose(env[inside], expected[inside], rtol=0.02)
    # The causal envelope of the same signal is the centred one delayed by half a window.
    causal = envelope(x, EmgChainConfig(), alignment="causal")[:, 0]
    np.testing.assert_allclose(causal[1100:7000], env[1000:6900], rtol=1e-9)


def test_unknown_alignment_is_refused():
    with pytest.raises(InvalidParameterError, match="centred | causal"):
        envelope(np.ones((10, 1)), EmgChainConfig(), alignment="ahead")


def _lag_of_peak_correlation(estimate, truth, max_lag=30):
    """The lag (samples) maximizing the correlation of estimate[k] with truth[k - lag]."""
    e, g = estimate - estimate.mean(), truth - truth.mean()
    lags = np.arange(-max_lag, max_lag + 1)
    scores = [
        np.dot(e[max(0, L) : len(e) + min(0, L)], g[max(0, -L) : len(g) - max(0, L)]) / (len(e) - abs(L)) for L in lags
    ]
    return int(lags[int(np.argmax(scores))])


def test_offline_stiffness_has_no_lag_against_its_generating_profile():
    """Centred (the offline default) the shipped sample's stiffness peaks in cross-correlation with its
    generating profile at lag 0 +- 1 sample at 100 Hz; the causal chain lags by about half a window (10)."""
    calibration = calibrate(read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv").signal, RATE).calibration
    recording = read_semg(RECORDINGS / "obstacle_course_synthetic_semg.csv")
    truth = np.loadtxt(RECORDINGS / "obstacle_course_synthetic_semg_truth.csv", delimiter=",", skiprows=1)
    lags = {}
    for alignment in ("centred", "causal"):
        env = envelope(recording.signal, EmgChainConfig(rate_hz=recording.rate_hz), alignment=alignment)
        sigma = stiffness_of_envelope(env, calibration.e_max)
        lags[alignment] = _lag_of_peak_correlation(stiffness_at(recording.t, sigma, truth[:, 0]), truth[:, 1])
    assert abs(lags["centred"]) <= 1, lags
    assert 8 <= lags["causal"] <= 12, lags
    default = stiffness_from_semg(recording.signal, recording.rate_hz, calibration)
    assert _lag_of_peak_correlation(stiffness_at(recording.t, default, truth[:, 0]), truth[:, 1]) == lags["centred"]


def _independent_emax(signal, windows, rate=RATE):
    """Eq. (2) by hand: scipy filters, a naive 200-sample moving RMS, the max of the sum in the windows."""
    b, a = scipy.signal.iirnotch(50.0, 30.0, fs=rate)
    hp = scipy.signal.butter(4, 20.0, "highpass", fs=rate, output="sos")
    filtered = scipy.signal.sosfilt(hp, scipy.signal.lfilter(b, a, signal, axis=0), axis=0)
    squares = filtered**2
    n = len(squares)
    rms = np.empty_like(squares)
    for k in range(n):
        rms[k] = np.sqrt(squares[max(0, k - 199) : k + 1].mean(axis=0))
    t = np.arange(n) / rate
    total = rms.sum(axis=1)
    inside = np.zeros(n, bool)
    for start, end in windows:
        inside |= (t >= start) & (t <= end)
    return total[inside].max()


def test_calibration_finds_planted_contractions_and_emax():
    """Three planted contractions found to within 100 ms; e_max equals eq. (2) computed independently."""
    recording = calibration_recording(seed=4)
    result = calibrate(recording.signal, RATE)
    assert result.warnings == []
    found = result.calibration.windows
    assert len(found) == 3
    for (start, end), (true_start, true_end) in zip(found, recording.contractions, strict=True):
        assert abs(start - true_start) <= 0.1 and abs(end - true_end) <= 0.1
    assert result.calibration.e_max == pytest.approx(_independent_emax(recording.signal, found), rel=1e-9)


@pytest.mark.parametrize("count", [2, 4])
def test_other_than_three_contractions_warns(count):
    """Two or four contractions are used, with a warning."""
    recording = calibration_recording(seed=5, count=count)
    result = calibrate(recording.signal, RATE)
    assert len(result.calibration.windows) == count
    assert result.warnings and "protocol asks for 3" in result.warnings[0]


def test_calibration_refuses_bad_signals():
    """No contraction, a flat signal, saturation and NaN each raise SignalError with a clear message."""
    t = np.arange(0, 10, 1 / RATE)
    rest = semg_for_stiffness(t, np.full(len(t), 0.05), seed=1).signal
    with pytest.raises(SignalError, match="no maximum voluntary contraction"):
        calibrate(rest, RATE)
    with pytest.raises(SignalError, match="flat"):
        calibrate(np.ones((5000, 8)), RATE)
    clipped = np.clip(calibration_recording(seed=2).signal, -30, 30)
    with pytest.raises(SignalError, match="saturated"):
        calibrate(clipped, RATE)
    broken = rest.copy()
    broken[100, 3] = np.nan
    with pytest.raises(SignalError, match="NaN"):
        calibrate(broken, RATE)


def test_stiffness_from_the_sample_semg_follows_its_generating_profile():
    """The shipped synthetic sEMG gives back its stiffness profile (correlation >= 0.9)."""
    calibration = calibrate(read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv").signal, RATE).calibration
    for name in ("obstacle_course_synthetic", "tilted_welding_synthetic"):
        recording = read_semg(RECORDINGS / f"{name}_semg.csv")
        sigma = stiffness_from_semg(recording.signal, recording.rate_hz, calibration)
        truth = np.loadtxt(RECORDINGS / f"{name}_semg_truth.csv", delimiter=",", skiprows=1)
        estimate = stiffness_at(recording.t, sigma, truth[:, 0])
        assert np.corrcoef(estimate, truth[:, 1])[0, 1] >= 0.9
        assert 0.0 <= sigma.min() and sigma.max() <= 1.0


def test_calibration_truth_file_matches_detection():
    """The shipped calibration's planted windows are found."""
    truth = json.loads((RECORDINGS / "mvc_calibration_synthetic_truth.json").read_text())
    found = calibrate(read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv").signal, RATE).calibration.windows
    assert truth["synthetic"] is True
    for (a, b), (c, d) in zip(found, truth["contractions"], strict=True):
        assert abs(a - c) <= 0.1 and abs(b - d) <= 0.1


def test_readers_accept_device_exports():
    """Header or not, t column or not (then a rate), any channel count, rates other than 1 kHz."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 3))
    no_header = "\n".join(",".join(f"{v:.6f}" for v in row) for row in x)
    recording = parse_semg_csv(no_header, rate_hz=2000.0)
    assert recording.signal.shape == (50, 3) and recording.rate_hz == 2000.0
    t = np.arange(50) / 2000.0
    with_t = "time,a,b,c\n" + "\n".join(",".join(f"{v:.9f}" for v in (ti, *row)) for ti, row in zip(t, x, strict=True))
    recording = parse_semg_csv(with_t)
    assert recording.rate_hz == pytest.approx(2000.0) and recording.channel_names == ["a", "b", "c"]
    with pytest.raises(SignalError, match="no t column"):
        parse_semg_csv(no_header)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("t,ch1\n0,abc\n", "not a number"),
        ("t,ch1\n0,1\n", "1 sample"),
        ("t\n0\n0.001\n", "no channel columns"),
        ("t,ch1\n0,1\n0.001,nan\n0.002,1\n", None),
    ],
)
def test_bad_semg_files_are_explained(text, message):
    """Empty, non-numeric, single-sample and channel-less files raise SignalError; NaN is refused on use."""
    if message is None:
        recording = parse_semg_csv(text)
        with pytest.raises(SignalError, match="NaN"):
            EmgChain(EmgChainConfig(), 1).process(recording.signal)
        return
    with pytest.raises(SignalError, match=message):
        parse_semg_csv(text)


def test_channel_count_must_match_the_calibration():
    """A recording with another channel count than its calibration is refused."""
    calibration = Calibration(e_max=100.0, channels=8, rate_hz=RATE, windows=[])
    with pytest.raises(SignalError, match="calibrate with the same armband"):
        stiffness_from_semg(np.zeros((100, 4)), RATE, calibration)


def test_calibration_json_round_trip_and_errors(tmp_path):
    """A calibration written and read back is equal; malformed JSON is explained."""
    calibration = Calibration(e_max=123.5, channels=8, rate_hz=RATE, windows=[[1.0, 2.0]])
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(calibration.to_dict()))
    assert read_calibration(path) == calibration
    path.write_text("{not json")
    with pytest.raises(InvalidParameterError, match="not valid JSON"):
        read_calibration(path)
    path.write_text('{"channels": 8}')
    with pytest.raises(InvalidParameterError, match="missing e_max"):
        read_calibration(path)


_PAIR = "must be a pair [t_start, t_end] of finite numbers in s with t_start < t_end"
_GOOD_CALIBRATION = '{"e_max": 1.5, "channels": 8, "rate_hz": 1000.0, "mains_hz": 50.0, "windows": [[1, 2], [3, 4]]}'


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("channels", '"eight"', 'channels must be a whole number in [1, 1024], got the string "eight"'),
        ("channels", '"8"', 'channels must be a whole number in [1, 1024], got the string "8"'),
        ("channels", "[1, 2]", "channels must be a whole number in [1, 1024], got a list [1, 2]"),
        ("channels", "null", "channels must be a whole number in [1, 1024], got null"),
        ("channels", "true", "channels must be a whole number in [1, 1024], got true"),
        ("channels", "8.5", "channels must be a whole number in [1, 1024], got 8.5"),
        ("channels", "0", "channels must be in [1, 1024], got 0"),
        ("channels", "1e30", "channels must be in [1, 1024], got 1e+30"),
        ("channels", "NaN", "channels must be a finite number in [1, 1024], got nan"),
        ("channels", "Infinity", "channels must be a finite number in [1, 1024], got inf"),
        ("e_max", '"big"', 'e_max must be a number > 0, got the string "big"'),
        ("e_max", "-1", "e_max must be > 0, got -1"),
        ("e_max", "NaN", "e_max must be a finite number > 0, got nan"),
        ("rate_hz", "{}", "rate_hz must be a number > 105 Hz, got an object {}"),
        ("rate_hz", "-5", "rate_hz must be > 105 Hz, got -5 Hz"),
        ("rate_hz", "105", "rate_hz must be > 105 Hz, got 105 Hz"),
        ("mains_hz", "55", "mains_hz must be 50 or 60 [Hz], got 55"),
        ("mains_hz", "NaN", "mains_hz must be 50 or 60 [Hz], got NaN"),
        ("mains_hz", '"50"', 'mains_hz must be 50 or 60 [Hz], got the string "50"'),
        ("windows", '"none"', 'windows must be a list of [t_start, t_end] pairs in s, got the string "none"'),
        ("windows", "[1, 2]", f"windows[0] {_PAIR}, got 1"),
        ("windows", "[[1, 2], [3, 4, 5]]", f"windows[1] {_PAIR}, got a list [3, 4, 5]"),
        ("windows", "[[2, 1]]", f"windows[0] {_PAIR}, got a list [2, 1]"),
        ("windows", "[[NaN, 1]]", f"windows[0] {_PAIR}, got a list [NaN, 1]"),
    ],
)  # fmt: skip
def test_a_wrong_calibration_field_is_named_with_what_was_found_and_what_is_valid(tmp_path, field, value, message):
    """Wrong types, NaN, out-of-range values and malformed windows: the file, the field, what it holds and
    what is valid, in one message (never a raw TypeError, ValueError or OverflowError)."""
    path = tmp_path / "cal.json"
    body = json.loads(_GOOD_CALIBRATION)
    path.write_text(json.dumps(body).replace(f'"{field}": {json.dumps(body[field])}', f'"{field}": {value}'))
    assert f'"{field}": {value}' in path.read_text()
    with pytest.raises(InvalidParameterError) as error:
        read_calibration(path)
    assert str(error.value) == f"{path}: {message}"


@pytest.mark.parametrize("mains", [50.0, 60.0])
def test_a_calibration_reads_exactly_when_its_rate_can_drive_the_chain(mains):
    """A calibration's rate is one the sEMG chain (notch at mains_hz) runs at: no calibration reads that
    could never have been computed, and none that could is refused."""
    for rate in np.linspace(2.0 * mains, 2.2 * mains, 41):
        try:
            EmgChainConfig(rate_hz=rate, mains_hz=mains)
            chain_runs = True
        except InvalidParameterError:
            chain_runs = False
        try:
            Calibration(e_max=1.0, channels=8, rate_hz=rate, windows=[], mains_hz=mains)
            reads = True
        except InvalidParameterError:
            reads = False
        assert reads == chain_runs == (rate > 2.1 * mains), rate


def test_a_good_calibration_reads_with_normalized_values(tmp_path):
    """The same file with valid fields reads back (whole floats as ints, pairs as float lists)."""
    path = tmp_path / "cal.json"
    path.write_text(_GOOD_CALIBRATION.replace('"channels": 8', '"channels": 8.0'))
    calibration = read_calibration(path)
    assert calibration == Calibration(e_max=1.5, channels=8, rate_hz=1000.0, windows=[[1.0, 2.0], [3.0, 4.0]])
    assert isinstance(calibration.channels, int)


def test_stiffness_with_a_wrong_calibration_fails_in_one_line(tmp_path, capsys):
    """`stiffness --calibration` with channels "eight": exit 2, one line naming the file and the field."""
    from app.cli import main

    path = tmp_path / "cal.json"
    path.write_text(_GOOD_CALIBRATION.replace('"channels": 8', '"channels": "eight"'))
    code = main(["stiffness", str(RECORDINGS / "obstacle_course_synthetic_semg.csv"), "--calibration", str(path),
                 "--out", str(tmp_path / "s.csv")])  # fmt: skip
    assert code == 2
    assert (
        capsys.readouterr().err
        == f'error: {path}: channels must be a whole number in [1, 1024], got the string "eight"\n'
    )
    assert not (tmp_path / "s.csv").exists()


def test_low_rates_cannot_carry_the_notch():
    """A rate too low for the 50 Hz notch is refused with the valid range."""
    with pytest.raises(InvalidParameterError, match="must be above"):
        EmgChainConfig(rate_hz=90.0)


def test_semg_alignment_reaches_the_stiffness_of_a_recording(tmp_path):
    """causal and centred differ by the RMS window's half-width in time: the causal stiffness lags ~100 ms."""
    from app.io import read_demonstration
    from app.semg import semg_stiffness_for_demonstration

    demo = read_demonstration(RECORDINGS / "obstacle_course_synthetic.csv")
    recording = read_semg(RECORDINGS / "obstacle_course_synthetic_semg.csv")
    calibration = calibrate(read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv").signal, RATE).calibration
    centred = semg_stiffness_for_demonstration(demo, recording, calibration, "centred").stiffness
    causal = semg_stiffness_for_demonstration(demo, recording, calibration, "causal").stiffness
    lags = np.arange(-30, 31)
    scores = [np.corrcoef(centred[30:-30], np.roll(causal, -lag)[30:-30])[0, 1] for lag in lags]
    assert lags[int(np.argmax(scores))] in (9, 10, 11)  # 100 ms at 100 Hz


@given(
    st.lists(
        st.tuples(st.floats(allow_nan=False, allow_infinity=False, width=64), st.integers(-(2**23), 2**23)),
        min_size=2,
        max_size=50,
    )
)
@settings(max_examples=50, deadline=None)
def test_a_live_takes_semg_reads_back_bit_for_bit(samples):
    """A take's sEMG written exact reads back unchanged: double64 samples of any magnitude (9 digits lose
    their last bits), 24-bit integers, and timestamps on a clock hours after boot."""
    from app.io import semg_csv

    signal = np.array(samples * 10, dtype=float)  # a file of a few samples is refused: long enough to read
    t = 31_000.123456789 + np.arange(len(signal)) * 1e-3
    back = parse_semg_csv(semg_csv(t - t[0], signal, exact=True))
    assert np.array_equal(back.signal, signal) and np.array_equal(back.t, t - t[0])
