"""INS model, EKF fusion of visual fixes and optical flow, flight simulation (issue 7).

Nothing is implemented here yet; the package exists so the layout is fixed from the start.
"""
