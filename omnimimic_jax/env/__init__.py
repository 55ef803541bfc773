"""The MJX Go2 environment: pure reset/step, DOCE, guidance, rewards, domain randomization."""
