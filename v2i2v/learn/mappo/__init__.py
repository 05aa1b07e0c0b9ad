"""Online fine-tuning: MAPPO with self-attention actor and critic, the three-phase curriculum,
the adaptive KL threshold and learning rate (paper Algorithm 2, eqs. 16-26)."""
