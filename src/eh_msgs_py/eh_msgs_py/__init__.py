"""Contract of the EH tracking stack: topics, message types, units, QoS, rates, conversions and
validation.
"""
