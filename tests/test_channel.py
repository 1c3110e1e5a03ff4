"""Channel: hand-computed path loss and Monte Carlo statistics of the fading."""

import numpy as np
import pytest

from cocogames.models.channel import (
    DEFAULT_CHANNEL,
    ChannelParams,
    expected_rss_dbm,
    rss_between_dbm,
    sample_fading_db,
    sample_link_fading_db,
)


def test_expected_rss_at_60m_by_hand():
    """Oracle: 16.0206 - 46.6777 - 30 log10(60) = -84.0016 dBm, computed by hand."""
    assert expected_rss_dbm(60.0) == pytest.approx(-84.00, abs=0.005)


def test_expected_rss_is_vectorised_and_floors_at_d0():
    """Oracle: at d <= d0 the loss is exactly L0, so RSS = T0 - L0; shape is preserved."""
    d = np.array([[0.0, 0.5], [1.0, 10.0]])
    out = expected_rss_dbm(d)
    assert out.shape == (2, 2)
    t0_l0 = DEFAULT_CHANNEL.tx_power_dbm - DEFAULT_CHANNEL.ref_loss_db
    np.testing.assert_allclose(out[0], t0_l0)
    assert out[1, 0] == pytest.approx(t0_l0)
    assert out[1, 1] == pytest.approx(t0_l0 - 30.0)  # one decade at n = 3 costs 30 dB


def test_rss_between_uses_3d_distance():
    """Oracle: a 3-4-5 triangle, so the distance is 5 m."""
    assert rss_between_dbm([0, 0, 0], [3, 0, 4]) == pytest.approx(expected_rss_dbm(5.0))


def test_sampled_fading_mean_and_variance():
    """Oracle: F ~ N(0, 32); with N = 200000 draws the sample mean is within 5 standard
    errors (5 * sqrt(32/N)) of 0 and the variance within 5 * sqrt(2 * 32² / N) of 32."""
    n = 200_000
    f = sample_fading_db(np.random.default_rng(0), n)
    assert abs(f.mean()) < 5 * np.sqrt(32.0 / n)
    assert abs(f.var() - 32.0) < 5 * np.sqrt(2 * 32.0 ** 2 / n)


def test_link_fading_is_symmetric_with_one_draw_per_link():
    """Invariant: one draw per unordered pair, shared by both directions, none on the diagonal."""
    f = sample_link_fading_db(np.random.default_rng(1), 6)
    np.testing.assert_array_equal(f, f.T)
    np.testing.assert_array_equal(np.diag(f), 0.0)
    assert len(np.unique(f[np.triu_indices(6, 1)])) == 15


def test_fading_off_gives_zeros():
    """Oracle: with fading disabled every draw is exactly 0."""
    off = ChannelParams(fading=False)
    assert not sample_fading_db(np.random.default_rng(0), 10, off).any()


def test_range_matches_sensitivity():
    """Oracle: the expected RSS at range_m() equals the sensitivity (about 51.5 m)."""
    r = DEFAULT_CHANNEL.range_m()
    assert expected_rss_dbm(r) == pytest.approx(DEFAULT_CHANNEL.sensitivity_dbm)
    assert 51 < r < 52


@pytest.mark.parametrize("field,value", [("exponent", 0.0), ("ref_distance_m", -1.0),
                                         ("fading_var_db2", -2.0), ("tx_power_dbm", np.nan)])
def test_bad_channel_parameters_are_refused(field, value):
    """Oracle: each impossible value raises an error naming the parameter."""
    with pytest.raises(ValueError, match=field):
        ChannelParams(**{field: value})
