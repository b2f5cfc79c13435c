"""The simulated robot and dressing scene: foot, sock, ray-cast camera, judge, scripted expert."""
