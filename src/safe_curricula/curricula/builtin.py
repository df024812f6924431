"""Import the built-in curriculum modules; each registers its named methods when imported."""

from safe_curricula.curricula import alp_gmm, currot, default, fixed, goal_gan, plr, scg, spdl, uniform  # noqa: F401
