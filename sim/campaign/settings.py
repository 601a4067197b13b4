"""How a campaign is run: operating range, configurations, revolutions, seeds (§7.4–7.5)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

from ..plain import plain as _plain
from .setup import CONFIGURATIONS, FDM_L, SPEEDS_HZ, TORQUES_NM, Configuration


def decoupled_series(configurations: Sequence[str]) -> str:
    """The uncalibrated series a campaign decouples by default (§7.5.2): TDM, as the
    thesis does, when it is among ``configurations``; otherwise the first PRCW
    configuration they list. No other one decouples best on every motor: in campaigns of
    2 speeds x 3 torques, TDM*'s series left the most calibrated ripple of the PRCW ones
    on the cdu motor and about the least on the 10-pole example.

    SIN alone is refused: its tables decouple (the design matrix has full rank), but SIN
    cancels no cogging, so its calibrated series cannot use the cogging estimate the
    calibration hands on; and on the cdu motor a calibration decoupled from SIN left the
    PRCW methods about 1.5 times the calibrated ripple of one decoupled from TDM.
    """
    cfgs = [Configuration.parse(c) for c in configurations]
    names = [c.name for c in cfgs]
    if "TDM" in names:
        return "TDM"
    prcw = [c.name for c in cfgs if c.compensates_cogging]
    if not prcw:
        raise ValueError(
            f"CampaignSettings.configurations {tuple(names)}: the PTD calibration decouples "
            "an uncalibrated PRCW series (TDM in the thesis, §7.5.2) and SIN cancels no "
            "cogging; add one of FDM, TDM, PLM, FDM*, TDM*"
        )
    return prcw[0]


@dataclass(frozen=True, kw_only=True, slots=True)
class CampaignSettings:
    """How the campaign is run.

    Parameters
    ----------
    speeds_hz : tuple of float
        Set speeds (Hz), default 0.5–1.0 in six steps (§7.5.2).
    torques : tuple of float
        Torque set-points (Nm), default 1–5 (§7.5.2).
    configurations : tuple of str
        Labels (``"TDM*"`` ...), default the six of fig. 7.23.
    revs : int
        Logged revolutions per set-point.
    seed : int
        Base seed of the noise sources.
    L : int
        FDM back-EMF harmonic limit (§7.4.2).
    N : int or None
        FDM current harmonic limit; None: :func:`~sim.campaign.setup.fdm_harmonic_limit`
        on each stage's estimate.
    oc_revs : int
        Revolutions per speed of the open-circuit test (§7.4.3).
    injection_tau, injection_f_hz : float
        Set-point of the harmonic injection (Nm, Hz), §7.5.1.
    injection_tables, injection_revs : int
        Tables with independent phases and revolutions logged per table.
    injection_amplitude : float
        Peak of each injected harmonic (Nm).
    min_coherence : float
        Orders kept for epsilon need this coherence (fig. 7.17: "very close to 1").
    decouple_with : str or None
        The uncalibrated series decoupled (§7.5.2). None (the default): TDM, as the thesis
        decouples, when it is among the configurations; otherwise the first PRCW
        configuration listed (:func:`decoupled_series`). Resolved to the label.
    induced : bool
        Also run the induced-error check of Table 7.1.
    parallel : bool
        Spread each batch of runs over the cores.
    """

    speeds_hz: tuple[float, ...] = SPEEDS_HZ
    torques: tuple[float, ...] = TORQUES_NM
    configurations: tuple[str, ...] = tuple(c.name for c in CONFIGURATIONS)
    revs: int = 2
    seed: int = 0
    L: int = FDM_L
    N: int | None = None
    oc_revs: int = 3
    injection_tau: float = 3.0
    injection_f_hz: float = 0.75
    injection_tables: int = 8
    injection_revs: int = 2
    injection_amplitude: float = 0.05
    min_coherence: float = 0.9
    decouple_with: str | None = None
    induced: bool = True
    parallel: bool = True

    def __post_init__(self) -> None:
        for name in ("speeds_hz", "torques", "configurations"):
            v = tuple(getattr(self, name))
            if not v:
                raise ValueError(f"CampaignSettings.{name}: at least one value is needed")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "speeds_hz", tuple(float(f) for f in self.speeds_hz))
        object.__setattr__(self, "torques", tuple(float(t) for t in self.torques))
        if len(self.speeds_hz) < 2:
            raise ValueError("CampaignSettings.speeds_hz: the open-circuit test needs two speeds")
        if len(set(self.torques)) < 2:
            raise ValueError(
                "CampaignSettings.torques: PTD decoupling needs at least two torque set-points"
            )
        cfgs = tuple(Configuration.parse(c).name for c in self.configurations)
        object.__setattr__(self, "configurations", cfgs)
        if self.decouple_with is None:
            object.__setattr__(self, "decouple_with", decoupled_series(cfgs))
        if Configuration.parse(self.decouple_with).name not in cfgs:
            raise ValueError(
                f"CampaignSettings.decouple_with {self.decouple_with!r} is not one of the "
                f"configurations {cfgs}"
            )
        if not Configuration.parse(self.decouple_with).compensates_cogging:
            raise ValueError("CampaignSettings.decouple_with: decouple a PRCW series, not SIN")
        for name in ("revs", "oc_revs", "injection_tables", "injection_revs"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"CampaignSettings.{name} must be a positive integer, got {v!r}")
        if self.injection_revs * self.injection_tables < 2:
            raise ValueError("CampaignSettings: the injection needs two revolutions or more")

    def to_dict(self) -> dict:
        """Plain dict."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}
