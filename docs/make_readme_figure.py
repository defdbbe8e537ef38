"""Make ``docs/readme-figure.png``, the README's figure, with the package itself.

    python docs/make_readme_figure.py

Scenario A of the paper reproduction (docs/scenarios.md §f.2), encoder offset 0: the
tracking errors of SMC, SMC_OB and SMC_RFNS with the paper's laws, and the
friction estimate of SMC_OB against the true friction torque.
"""

import pathlib

import numpy as np

from frictionlab.experiments import paper
from frictionlab.friction import lugre_force
from frictionlab.plotting import new_figure


FIGURE_PATH = pathlib.Path(__file__).with_name("readme-figure.png")


def main(path=FIGURE_PATH):
    sc = paper.scenario("A")
    runs = {name: paper.run_case(sc, name) for name in ("SMC", "SMC_OB_paper", "SMC_RFNS_paper")}
    fig, ax = new_figure(2, 1, sharex=True, figsize=(8, 5))
    for name, r in runs.items():
        ax[0, 0].plot(r.t[:-1], r.error * 1e3, lw=0.8, label=name)
    ax[0, 0].set_ylabel("error θ_d − θ [mrad]")
    ax[0, 0].legend(fontsize=8, ncol=3, loc="upper right")
    ob = runs["SMC_OB_paper"]
    true_friction = [lugre_force(w, z, sc.plant.friction) for w, z in zip(ob.omega, ob.z)]
    ax[1, 0].plot(ob.t, np.array(true_friction) * 1e3, "k", lw=0.8, label="true τ_f")
    ax[1, 0].plot(ob.t[:-1], ob["tau_f_hat"] * 1e3, lw=0.8, label="SMC_OB estimate τ̂_f")
    ax[1, 0].set_ylabel("friction [mN·m]")
    ax[1, 0].set_xlabel("time [s]")
    ax[1, 0].set_xlim(0, 20)
    ax[1, 0].legend(fontsize=8, loc="upper right")
    fig.suptitle("Scenario A (friction +30 %, load torque, 8000-count encoder)")
    fig.savefig(path, dpi=100)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
