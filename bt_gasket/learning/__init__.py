"""Learning from demonstrations: the Diffusion Policy baseline (Chi et al., 2023).

dataset.py (LeRobot v3.0 files), demos.py (recording the Binary+ demonstrator on the twin),
observation.py (what a policy sees), schedule.py (DDPM/DDIM), model.py (the networks),
policy.py (the DiffusionPolicy module, save and load), policies.py (which policy a skill
runs: a registered stub or a trained one; no torch), train.py (training), gym_env.py (the
Gymnasium environment). Only schedule, model, policy and train import torch; see
docs/learning.md.
"""
