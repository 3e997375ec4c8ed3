"""lta_policies: networks, observations, metrics, training env, PPO training, policy nodes."""

from pathlib import Path

DATA_DIR = Path(__file__).parent / "data"
SHIPPED_LOCOMOTION_POLICY = DATA_DIR / "pi_L_bio.pt"  # with its provenance in pi_L_bio.json
