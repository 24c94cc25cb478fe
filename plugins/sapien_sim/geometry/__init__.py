"""The simulated world's geometry, without SAPIEN: the float64 URDF chain and its IK, the world's
options and the layout they give, pinhole optics, ground-truth projections and the paper's
scenario. Ground truth, `uvs validate` and the benchmarks' random starts use it; only the modules
one level up build and render a SAPIEN scene."""
