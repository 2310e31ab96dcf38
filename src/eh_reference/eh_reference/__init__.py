"""Chen-attractor reference publisher (eq. 10) with exact derivatives to fourth order, smooth
engagement and test profiles.
"""
