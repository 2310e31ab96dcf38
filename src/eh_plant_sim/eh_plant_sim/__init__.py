"""Electrohydraulic actuator simulator (Loukianov et al. 2009, Sec. II and IV): pure plant core and a
thin rclpy node.
"""
