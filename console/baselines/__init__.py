"""ACT and Diffusion Policy beside ours: LeRobot in its own environment, behind a worker process.

``environment`` builds ``.venv-lerobot``; ``train`` runs ``lerobot-train`` there on our export;
``protocol`` / ``worker`` / ``client`` are the process boundary the console talks across (the console
side never imports lerobot).
"""
