# Postural synergies: RH8D kinematics, grasp data, the cVAE and its ONNX posture decoder.
"""synergy: grasp type + grasp size -> hand posture."""
