"""How heavy may the probe tip be before the identification fails? (a measured limit)

Twin campaigns of the paper's design (11 cases, 3 springs: p = 2 / 1 / 1.2 mm, b_c = 3 / 6 /
5 N s/m), simulated by ``simulate --mode passive`` with a tip mass m_pt from the paper's 3 g to
the 3 kg of its Fig. 7b-c, noise 10 ms / 0.5 mm/s with the stderr columns given; 8 campaigns
per mass. Printed: |p - truth| < 0.2 mm and the standardised errors of p.

Run from the repository root (about a minute)::

    python reports/coverage/heavy_tip.py
"""

from __future__ import annotations

import warnings

import numpy as np

from dockfit.identification import identify_campaign
from dockfit.twin.campaign import make_twin_campaign

P = {130.0: 0.002, 220.0: 0.001, 270.0: 0.0012}
B = {130.0: 3.0, 220.0: 6.0, 270.0: 5.0}


def main() -> None:
    for m_pt in (0.003, 0.3, 1.0, 2.0, 2.5, 3.0):
        hits, zs, zb = [], [], []
        for seed in range(8):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                c = make_twin_campaign(p=P, b_c=B, d_dc=0.0103, seed=seed, m_pt=m_pt)
                r = identify_campaign(c, cv=False, progress=False)
            for s in r.springs:
                k = s.k_cp_nominal
                hits.append(abs(s.p.value - P[k]) < 2e-4)
                if s.p.stderr:
                    zs.append((s.p.value - P[k]) / s.p.stderr)
                if s.b_c.stderr:
                    zb.append((s.b_c.value - B[k]) / s.b_c.stderr)
        print(
            f"m_pt = {m_pt:g} kg: p within 0.2 mm {np.mean(hits):.0%} of {len(hits)} springs; "
            f"z(p) mean {np.mean(zs):+.2f} sd {np.std(zs):.2f}; z(b_c) mean {np.mean(zb):+.2f} "
            f"sd {np.std(zb):.2f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
