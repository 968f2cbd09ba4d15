"""Learning on cached features: imitation for guide_pick."""
