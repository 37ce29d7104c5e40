# Seed Robotics RH8D hand driver: Dynamixel 2.0 bus, the hand as named joints, the virtual hand.
"""rh8d: bus driver, hand model and virtual RH8D."""
