"""Time integration: the paper's explicit scheme (symplectic Euler), with gravity.

``v(t+dt) = v + dt (F/m + g)``, ``w(t+dt) = w + dt M/j``, ``x(t+dt) = x + dt v(t+dt)`` with
positions in float64 (a creeping particle moves 1e-9 m a step, below float32 spacing at 1 m),
and, when orientation is tracked, the incremental rotation ``dalpha = dt w(t+dt)`` applied to a
unit quaternion. Thread 0 also advances the step counter and the simulated time, which live on
the device so that a captured graph replays them. A particle that has moved a quarter of the
neighbour skin asks for a list rebuild (done between chunks of steps), and so does one whose
speed would take it past half the skin within two chunks (`horizon_sq`), so that the list does
not go stale within the chunk that runs before the rebuild; one that has moved half the skin
marks the list as possibly stale, which the run-time guard reports.
"""
from __future__ import annotations

import functools

import warp as wp


@functools.cache
def integrate_kernel(*, spin: bool, orientation: bool, insertion: bool, verlet: bool = False, implicit: bool = False):
    """The integration kernel for one combination of features.

    With `verlet` it is the first half of velocity Verlet instead: half kick with the old
    forces, drift, and a predicted end-of-step velocity ``v_half + dt/2 a_old`` for the force
    evaluation (velocity-dependent DFC stresses need it for second order); `verlet_kick_kernel`
    then completes the step with the new forces.

    With `implicit` (symplectic Euler only) the viscous part is treated implicitly per particle:
    ``(m I + 2 dt D) dv = dt (F + m g)`` with `D` the summed linearised viscous resistance of the
    particle's contacts (and likewise for spin). A steady state (F = 0) is unchanged, so creep
    rates are those of the explicit law, but the step no longer has a viscous stability limit:
    the factor 2 makes the relative velocity of a pair decay monotonically, ``m / (m + 2 dt k)``
    per step, however stiff the damping."""

    @wp.kernel(module="unique")
    def integrate(
        inv_mass: wp.array(dtype=wp.float32),
        inv_inertia: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        gravity: wp.array(dtype=wp.vec3f),
        dt: wp.float32,
        force: wp.array(dtype=wp.vec3f),
        torque: wp.array(dtype=wp.vec3f),
        active: wp.array(dtype=wp.int32),
        x: wp.array(dtype=wp.vec3d),
        v: wp.array(dtype=wp.vec3f),
        w: wp.array(dtype=wp.vec3f),
        q: wp.array(dtype=wp.quatf),
        step: wp.array(dtype=wp.int32),
        time: wp.array(dtype=wp.float64),
        x_ref: wp.array(dtype=wp.vec3d),
        trigger_sq: wp.float64,
        stale_sq: wp.float64,
        horizon_sq: wp.float64,
        rebuild: wp.array(dtype=wp.int32),
        stale: wp.array(dtype=wp.int32),
        v_half: wp.array(dtype=wp.vec3f),
        w_half: wp.array(dtype=wp.vec3f),
        mass: wp.array(dtype=wp.float32),
        inertia: wp.array(dtype=wp.float32),
        damping: wp.array(dtype=wp.mat33f),
        damping_rot: wp.array(dtype=wp.mat33f),
    ):
        i = wp.tid()
        if i == 0:
            step[0] = step[0] + 1
            time[0] = time[0] + wp.float64(dt)
        if wp.static(insertion):
            if active[i] == 0:
                return
        accel = force[i] * inv_mass[i] + gravity[world[i]]
        if wp.static(implicit):
            eye = wp.identity(n=3, dtype=wp.float32)
            m_i = mass[i]
            accel = wp.inverse(m_i * eye + (2.0 * dt) * damping[i]) * (m_i * accel)
        v_new = v[i] + dt * accel
        if wp.static(verlet):
            v_new = v[i] + 0.5 * dt * accel
            v_half[i] = v_new
            v[i] = v_new + 0.5 * dt * accel
        else:
            v[i] = v_new
        x_new = x[i] + wp.vec3d(v_new * dt)
        x[i] = x_new
        moved = x_new - x_ref[i]
        moved_sq = wp.dot(moved, moved)
        # the distance covered by the end of the next chunk, |moved| + |v| horizon, bounded by
        # sqrt(2 (moved^2 + (|v| horizon)^2)) (no square root)
        ahead_sq = wp.float64(wp.dot(v_new, v_new)) * horizon_sq
        if moved_sq > trigger_sq or wp.float64(2.0) * (moved_sq + ahead_sq) > stale_sq:
            rebuild[0] = 1  # rebuild the neighbour list at the next chunk boundary
            if moved_sq > stale_sq:
                stale[world[i]] = 1  # past half the skin: the list may have missed a contact
        if wp.static(spin):
            alpha = inv_inertia[i] * torque[i]
            if wp.static(implicit):
                j_i = inertia[i]
                alpha = wp.inverse(j_i * wp.identity(n=3, dtype=wp.float32) + (2.0 * dt) * damping_rot[i]) * torque[i]
            w_new = w[i] + dt * alpha
            if wp.static(verlet):
                w_new = w[i] + 0.5 * dt * alpha
                w_half[i] = w_new
                w[i] = w_new + 0.5 * dt * alpha
            else:
                w[i] = w_new
            if wp.static(orientation):
                angle = wp.length(w_new) * dt
                if angle > 0.0:
                    dq = wp.quat_from_axis_angle(wp.normalize(w_new), angle)
                    q[i] = wp.normalize(dq * q[i])

    return integrate


@functools.cache
def verlet_kick_kernel(*, spin: bool, insertion: bool):
    """Second half of velocity Verlet: ``v = v_half + dt/2 a_new`` (and the same for spin)."""

    @wp.kernel(module="unique")
    def verlet_kick(
        inv_mass: wp.array(dtype=wp.float32),
        inv_inertia: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        gravity: wp.array(dtype=wp.vec3f),
        dt: wp.float32,
        force: wp.array(dtype=wp.vec3f),
        torque: wp.array(dtype=wp.vec3f),
        active: wp.array(dtype=wp.int32),
        v_half: wp.array(dtype=wp.vec3f),
        w_half: wp.array(dtype=wp.vec3f),
        v: wp.array(dtype=wp.vec3f),
        w: wp.array(dtype=wp.vec3f),
    ):
        i = wp.tid()
        if wp.static(insertion):
            if active[i] == 0:
                return
        v[i] = v_half[i] + 0.5 * dt * (force[i] * inv_mass[i] + gravity[world[i]])
        if wp.static(spin):
            w[i] = w_half[i] + 0.5 * dt * inv_inertia[i] * torque[i]

    return verlet_kick
