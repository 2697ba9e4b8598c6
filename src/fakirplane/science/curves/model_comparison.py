"""Which stability law fits a curve better: 1/(1 + h/lambda) against exp(-h/lambda), by AIC."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ...contracts import MODEL_COMPARISON
from .. import law as law_mod
from .fits import fit_bottom


def compare_laws(
    angle_deg, h_mm, run=None, curve: str = "start", laws=law_mod.LAWS, **kwargs
) -> pd.DataFrame:
    """Fit each law and rank them by AIC (BIC equal in ranking when parameter counts match).

    One row per law: curve, law, n_points, chisqr, aic, bic, delta_aic, delta_bic,
    akaike_weight, preferred, identified, then its fitted theta1_deg, theta2_deg, lambda_mm.
    """
    rows = []
    for law in laws:
        fit = fit_bottom(angle_deg, h_mm, run=run, curve=curve, law=law, **kwargs)
        rows.append(
            {
                "curve": curve,
                "law": law,
                "n_points": fit.n_points,
                "chisqr": fit.chisqr,
                "aic": fit.aic,
                "bic": fit.bic,
                "identified": fit.identified,
                **fit.values,  # theta1_deg, theta2_deg, lambda_mm: what the residuals come from
            }
        )
    df = pd.DataFrame(rows)
    df["delta_aic"] = df["aic"] - df["aic"].min()
    df["delta_bic"] = df["bic"] - df["bic"].min()
    w = np.exp(-0.5 * df["delta_aic"].to_numpy())
    df["akaike_weight"] = w / w.sum()
    df["preferred"] = df["aic"] == df["aic"].min()
    # The columns of contracts.MODEL_COMPARISON (but the dataset its caller adds), then the
    # fitted values of each law.
    columns = [c for c in MODEL_COMPARISON.columns if c != "dataset"]
    return df[columns + [c for c in df.columns if c not in columns]]
