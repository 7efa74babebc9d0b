"""Pure decision making for the guide robot: numpy/scipy only, never MuJoCo."""
