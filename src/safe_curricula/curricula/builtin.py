"""Import the built-in curriculum modules; each registers its named methods when imported."""

from safe_curricula.curricula import alp_gmm, currot, default, fixed, plr, scg, spdl, uniform  # noqa: F401
