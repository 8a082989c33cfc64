"""MCOTSK, the multi-continuous-output TSK fuzzy actor, and its supervised and DDPG training (issues 5-6)."""
