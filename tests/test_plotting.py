"""``Result.plot``: every channel panel of the built-in controllers says its unit."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

import frictionlab as fl  # noqa: E402

# Units by dimensional analysis of the laws (docs/algorithms.md): e = θ_d − θ, s = ė + k1 e,
# ẑ a bristle deflection (an angle on a rotary plant), σ0 a stiffness per rad, σ1 and σ2
# dampings per rad/s, τ̂ a torque, ‖Ŵ‖ of RFNN output weights on unit memberships a torque,
# V = ½ J s² + ... an energy.
ROTARY = {"e": "rad", "s": "rad/s", "zhat": "rad", "zhat_dot": "rad/s", "tau_f_hat": "N·m",
          "mu0_hat": "N·m/rad", "mu1_hat": "N·m·s/rad", "mu2_hat": "N·m·s/rad",
          "tau_d_hat": "N·m", "W_norm": "N·m", "tau_us_hat": "N·m", "E_hat": "N·m"}
TRANSLATIONAL = {"s": "m/s", "zhat": "m", "tau_f_hat": "N", "mu0_hat": "N/m",
                 "mu1_hat": "N·s/m"}


def _labels(result, channels):
    fig = result.plot(channels=tuple(channels))
    try:
        return [a.get_ylabel() for a in fig.axes[3:]]
    finally:
        plt.close(fig)


def test_rotary_channels_carry_units():
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_RFNS(law="psv"), duration=0.05)
    assert set(ROTARY) <= set(r.channel_names)
    assert _labels(r, ROTARY) == [f"{name} [{unit}]" for name, unit in ROTARY.items()]


@pytest.mark.parametrize("law, unit", [("psv", "J"), ("paper", "mixed units")])
def test_lyapunov_channel_unit_follows_the_law_set(law, unit):
    # the PSV's V is an energy; the paper's V1 adds ½ J s² to ½ z̃² (docs/errata.md, erratum 8)
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(law=law), duration=0.05)
    assert _labels(r, ["V"]) == [f"V [{unit}]"]


def test_translational_channels_read_newton_and_metre():
    r = fl.simulate(fl.preset("canudas1995"), fl.SMC_OB(law="psv"), duration=0.05)
    assert _labels(r, TRANSLATIONAL) == [f"{n} [{u}]" for n, u in TRANSLATIONAL.items()]


def test_unknown_channel_keeps_its_name():
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=0.05)
    r.add_channel("my_estimate", r.u * 2)
    assert _labels(r, ["my_estimate"]) == ["my_estimate"]


def test_live_views_warn_nothing_under_the_notebooks_matplotlib_settings(recwarn):
    # the notebooks turn constrained layout on (frictionlab.notebook.setup_matplotlib); the
    # explorers' fixed-layout figures must not print matplotlib's layout-engine warning
    import matplotlib

    from frictionlab.widgets import SMCView

    with matplotlib.rc_context({"figure.constrained_layout.use": True}):
        SMCView(duration=1.0).update(k1=40.0)
    assert [str(w.message) for w in recwarn.list] == []
