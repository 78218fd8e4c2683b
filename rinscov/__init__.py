"""rinscov: error analysis of rotation-modulated inertial navigation systems.

Conventions charter
===================
Every module of rinscov follows these rules; ``docs/conventions.md`` holds
the long form with the sign of every error state.

Frames
------
``i``  inertial (Earth-centred, z to the north pole, not rotating);
``e``  Earth-centred Earth-fixed (WGS-84);
``n``  local level navigation frame, East-North-Up (ENU);
``b``  vehicle body frame: right, forward, up;
``p``  the IMU on its rotating mount; ``p = b`` at mount angle 0.

Names
-----
``C_ab`` is the direction cosine matrix that maps a b-frame vector into the
a frame: ``v_a = C_ab @ v_b``.  The paper's :math:`C_p^b` is ``C_bp``.
``omega_ab_c`` is the angular rate of frame b relative to frame a, resolved
in frame c (``omega_ib_b``, ``omega_bp_p``, ``omega_ie_n``).  ``f_p`` is the
specific force resolved in p.  Time series put time first: ``C_bp`` of shape
``(n, 3, 3)``, ``omega_bp_p`` of shape ``(n, 3)``.

Units
-----
SI inside, always: seconds, metres, radians, rad/s, m/s^2, rad/sqrt(s),
m/s/sqrt(s), dimensionless scale factors.  Only the file-loading layer
(:mod:`rinscov.io.units`, :mod:`rinscov.io.modelfiles`) and the reports see other
units; they convert at the border.  Conversion constants carry their units in
their names (``DEG_PER_H``: rad/s in one deg/h).

Sensor errors (paper eqs. 3, 6-8)
--------------------------------
Errors live in the p frame::

    d_omega_p = (dK_g + dA_g) omega_ip_p + eps_p + n_p
    d_f_p     = (dK_a + dA_a) f_p + nabla_p + r_p
    omega_ip_p = C_pb omega_ib_b + omega_bp_p

with ``dK = diag(k_plus + k_minus * sign(input))``: ``k_minus`` is, inside
rinscov, always the paper's *half-difference* of the positive- and
negative-input scale factors; a file written in the full-difference
convention is halved on loading.  ``dA`` has a zero diagonal; element
``(i, j)`` couples the input on axis ``j`` into sensor ``i``.  A measured
quantity is the true one plus its error (``omega_meas = omega + d_omega``).

Rotation schemes
----------------
A scheme is an ordered list of segments, ``Rotate(axis, angle, rate[,
accel])`` and ``Stop(duration)``.  Angles are signed: a positive angle is a
right-handed rotation of p about the axis.  ``axes_frame = "p"`` means the
axis is fixed in the IMU frame at the segment's start (the inner axis of a
gimbal); ``"b"`` means fixed in the body frame (the outer axis).  Either way
``C_bp(t) = C_bp(t_start) @ R(u_p, theta(t))`` with ``u_p`` the axis in p,
and ``omega_bp_p = u_p * theta_dot``.  Position letters of the paper:
A = 0, B = 90, C = 180, D = 270 deg about z.

Layers (one way only, checked by import-linter)
-----------------------------------------------
the core (``earth``, ``frames``, ``imu``, ``schemes``, ``timeline``,
``fusion``, ``scenario``) <- ``modulation`` <- the two models, independent of
each other (``linear``, ``truth``) and ``symbolic`` <- analyses (``design``,
``simulation``, ``worksize``, ``sweep``) <- files (``io``: units, model and scenario
files, the built-in models) <- reports and the gate <- ``cli``; ``errors``
(the one error root, :class:`rinscov.errors.RinscovError`) and ``atomic``
(the one atomic writer) and ``parallel`` (BLAS threads, worker processes,
Dask) sit below everything.  The numerics never import
pint, TOML parsers, matplotlib or the CLI.
"""

__version__ = "0.1.0"
