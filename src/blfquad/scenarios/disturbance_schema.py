"""The schema of d_1..d_6 of eq. 1, the disturbance (``[disturbance]``, scenarios/disturbance.py flies it): one
kind, or a list of terms summed. Part of the configuration schema (scenarios/schema.py re-exports it)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from blfquad.scenarios.effect import applies
from blfquad.scenarios.fields import NonNeg, PosFloat, Strict, Vec3, Vec6

_ALONE = {"terms": [[]]}  # a key of the single-kind form acts only without terms


# a step's time, a gust's time and length act only when there is a step or a gust (a zero one changes nothing)
_A_STEP = {"step": {"any_not": [0.0]}}
_A_GUST = {"gust": {"any_not": [0.0]}}


class DisturbanceTerm(Strict):
    """One term of ``disturbance.terms``: only its own kind (the paper's d_1..d_6 is a term of its own)."""

    kind: Literal["paper", "step", "gust"] = Field(description="the term's kind: paper, step or gust")
    scale: NonNeg = Field(
        1.0, description="multiplies the paper's d_1..d_6", json_schema_extra=applies({"kind": ["paper"]})
    )
    step: Vec6 = Field(
        [0.0] * 6, description="from step_time_s on (m/s^2, rad/s^2)", json_schema_extra=applies({"kind": ["step"]})
    )
    step_time_s: NonNeg = Field(0.0, description="s", json_schema_extra=applies({"kind": ["step"], **_A_STEP}))
    gust: Vec3 = Field(
        [0.0] * 3,
        description="1-cosine gust amplitude on d_1..d_3 [m/s^2]",
        json_schema_extra=applies({"kind": ["gust"]}),
    )
    gust_time_s: NonNeg = Field(0.0, description="s", json_schema_extra=applies({"kind": ["gust"], **_A_GUST}))
    gust_duration_s: PosFloat = Field(1.0, description="s", json_schema_extra=applies({"kind": ["gust"], **_A_GUST}))


class DisturbanceConfig(Strict):
    """d_1..d_6 of eq. 1 (scenarios/disturbance.py): one kind (``step`` and ``gust`` add to the paper's d_1..d_6
    times ``scale``), or ``terms``, a list of terms summed, each only its own kind."""

    kind: Literal["paper", "none", "step", "gust"] = Field("paper", json_schema_extra=applies(_ALONE))
    scale: NonNeg = Field(
        1.0,
        description="multiplies the paper's d_1..d_6",
        json_schema_extra=applies({**_ALONE, "kind": ["paper", "step", "gust"]}),
    )
    step: Vec6 = Field(
        [0.0] * 6,
        description="added to d_1..d_6 from step_time_s (m/s^2, rad/s^2)",
        json_schema_extra=applies({**_ALONE, "kind": ["step"]}),
    )
    step_time_s: NonNeg = Field(
        0.0, description="s", json_schema_extra=applies({**_ALONE, "kind": ["step"], **_A_STEP})
    )
    gust: Vec3 = Field(
        [0.0] * 3,
        description="1-cosine gust amplitude on d_1..d_3 [m/s^2]",
        json_schema_extra=applies({**_ALONE, "kind": ["gust"]}),
    )
    gust_time_s: NonNeg = Field(
        0.0, description="s", json_schema_extra=applies({**_ALONE, "kind": ["gust"], **_A_GUST})
    )
    gust_duration_s: PosFloat = Field(
        1.0, description="s", json_schema_extra=applies({**_ALONE, "kind": ["gust"], **_A_GUST})
    )
    terms: list[DisturbanceTerm] = Field(
        default_factory=list, description="[{kind = ...}, ...]: terms summed, instead of the keys above"
    )

    def term_list(self) -> list[DisturbanceTerm]:
        """The terms flown: ``terms``, or the single kind as terms (``step``: the paper's, then the step)."""
        if self.terms:
            return list(self.terms)
        if self.kind == "none":
            return []
        out = [DisturbanceTerm(kind="paper", scale=self.scale)]
        if self.kind == "step":
            out.append(DisturbanceTerm(kind="step", step=self.step, step_time_s=self.step_time_s))
        elif self.kind == "gust":
            out.append(
                DisturbanceTerm(
                    kind="gust", gust=self.gust, gust_time_s=self.gust_time_s, gust_duration_s=self.gust_duration_s
                )
            )
        return out
