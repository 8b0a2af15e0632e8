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

from warpdfc.engine.periodic import PeriodicBox, periodic_funcs


@functools.cache
def integrate_kernel(*, spin: bool, orientation: bool, insertion: bool, verlet: bool = False, implicit: bool = False,
                     periodic: int = 0, lees_edwards: bool = False):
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
    per step, however stiff the damping.

    With a `periodic` axis mask (`warpdfc.engine.periodic`) a centre that left the box comes
    back through the opposite face (with the Lees-Edwards jump of its x velocity), the motion
    since the list build is taken by the minimum image, and the clock is left to
    `advance_clock_kernel` (launched next): every thread reads the time for the offset."""
    if periodic:
        minimum_image, wrap_into_box, _ = periodic_funcs(periodic, lees_edwards)

    @wp.kernel(module="unique")
    def integrate(
        # Model:
        inv_mass: wp.array(dtype=wp.float32),
        inv_inertia: wp.array(dtype=wp.float32),
        mass: wp.array(dtype=wp.float32),
        inertia: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        gravity: wp.array(dtype=wp.vec3f),
        dt: wp.float32,
        boxes: wp.array(dtype=PeriodicBox),
        # In:
        trigger_sq: wp.float64,
        stale_sq: wp.float64,
        horizon_sq: wp.float64,
        # State in:
        force_in: wp.array(dtype=wp.vec3f),
        torque_in: wp.array(dtype=wp.vec3f),
        active_in: wp.array(dtype=wp.int32),
        x_ref_in: wp.array(dtype=wp.vec3d),
        damping_in: wp.array(dtype=wp.mat33f),
        damping_rot_in: wp.array(dtype=wp.mat33f),
        # State out:
        x_out: wp.array(dtype=wp.vec3d),
        v_out: wp.array(dtype=wp.vec3f),
        w_out: wp.array(dtype=wp.vec3f),
        q_out: wp.array(dtype=wp.quatf),
        step_out: wp.array(dtype=wp.int32),
        time_out: wp.array(dtype=wp.float64),
        rebuild_out: wp.array(dtype=wp.int32),
        stale_out: wp.array(dtype=wp.int32),
        v_half_out: wp.array(dtype=wp.vec3f),
        w_half_out: wp.array(dtype=wp.vec3f),
    ):
        i = wp.tid()
        if wp.static(periodic == 0):
            if i == 0:
                step_out[0] = step_out[0] + 1
                time_out[0] = time_out[0] + wp.float64(dt)
        if wp.static(insertion):
            if active_in[i] == 0:
                return
        accel = force_in[i] * inv_mass[i] + gravity[world[i]]
        if wp.static(implicit):
            eye = wp.identity(n=3, dtype=wp.float32)
            m_i = mass[i]
            accel = wp.inverse(m_i * eye + (2.0 * dt) * damping_in[i]) * (m_i * accel)
        v_new = v_out[i] + dt * accel
        if wp.static(verlet):
            v_new = v_out[i] + 0.5 * dt * accel
            v_half_out[i] = v_new
            v_out[i] = v_new + 0.5 * dt * accel
        else:
            v_out[i] = v_new
        x_new = x_out[i] + wp.vec3d(v_new * dt)
        if wp.static(periodic != 0):
            box = boxes[world[i]]
            t_next = time_out[0] + wp.float64(dt)  # the clock after this step (advanced next)
            v_end = v_out[i]
            x_new, v_wrapped = wrap_into_box(x_new, v_end, box, t_next)
            if wp.static(lees_edwards):
                jump = v_wrapped - v_end
                v_out[i] = v_wrapped
                v_new = v_new + jump
                if wp.static(verlet):
                    v_half_out[i] = v_half_out[i] + jump
        x_out[i] = x_new
        moved = x_new - x_ref_in[i]
        if wp.static(periodic != 0):
            moved, dv_unused = minimum_image(moved, boxes[world[i]], time_out[0] + wp.float64(dt))
        moved_sq = wp.dot(moved, moved)
        # the distance covered by the end of the next chunk, |moved| + |v| horizon, bounded by
        # sqrt(2 (moved^2 + (|v| horizon)^2)) (no square root)
        ahead_sq = wp.float64(wp.dot(v_new, v_new)) * horizon_sq
        if moved_sq > trigger_sq or wp.float64(2.0) * (moved_sq + ahead_sq) > stale_sq:
            rebuild_out[0] = 1  # rebuild the neighbour list at the next chunk boundary
            if moved_sq > stale_sq:
                stale_out[world[i]] = 1  # past half the skin: the list may have missed a contact
        if wp.static(spin):
            alpha = inv_inertia[i] * torque_in[i]
            if wp.static(implicit):
                j_i = inertia[i]
                eye_rot = wp.identity(n=3, dtype=wp.float32)
                alpha = wp.inverse(j_i * eye_rot + (2.0 * dt) * damping_rot_in[i]) * torque_in[i]
            w_new = w_out[i] + dt * alpha
            if wp.static(verlet):
                w_new = w_out[i] + 0.5 * dt * alpha
                w_half_out[i] = w_new
                w_out[i] = w_new + 0.5 * dt * alpha
            else:
                w_out[i] = w_new
            if wp.static(orientation):
                angle = wp.length(w_new) * dt
                if angle > 0.0:
                    dq = wp.quat_from_axis_angle(wp.normalize(w_new), angle)
                    q_out[i] = wp.normalize(dq * q_out[i])

    return integrate


@functools.cache
def verlet_kick_kernel(*, spin: bool, insertion: bool):
    """Second half of velocity Verlet: ``v = v_half + dt/2 a_new`` (and the same for spin)."""

    @wp.kernel(module="unique")
    def verlet_kick(
        # Model:
        inv_mass: wp.array(dtype=wp.float32),
        inv_inertia: wp.array(dtype=wp.float32),
        world: wp.array(dtype=wp.int32),
        gravity: wp.array(dtype=wp.vec3f),
        dt: wp.float32,
        # State in:
        force_in: wp.array(dtype=wp.vec3f),
        torque_in: wp.array(dtype=wp.vec3f),
        active_in: wp.array(dtype=wp.int32),
        v_half_in: wp.array(dtype=wp.vec3f),
        w_half_in: wp.array(dtype=wp.vec3f),
        # State out:
        v_out: wp.array(dtype=wp.vec3f),
        w_out: wp.array(dtype=wp.vec3f),
    ):
        i = wp.tid()
        if wp.static(insertion):
            if active_in[i] == 0:
                return
        v_out[i] = v_half_in[i] + 0.5 * dt * (force_in[i] * inv_mass[i] + gravity[world[i]])
        if wp.static(spin):
            w_out[i] = w_half_in[i] + 0.5 * dt * inv_inertia[i] * torque_in[i]

    return verlet_kick


def eval_integration(kernel, model, state, *, skin: float, look_ahead: float) -> None:
    """Advance `state` by one step with `kernel` (`integrate_kernel`): a particle asks for a
    list rebuild past a quarter of the `skin` (m), or when its speed would take it past half the
    skin within `look_ahead` (s), and marks the list stale past half the skin."""
    m, s = model, state
    wp.launch(kernel, dim=m.n_particles,
              inputs=[m.inv_mass, m.inv_inertia, m.mass, m.inertia, m.world, m.gravity, m.dt, m.boxes,
                      (0.25 * skin) ** 2, (0.5 * skin) ** 2, look_ahead ** 2,
                      s.force, s.torque, s.active, s.x_ref, s.damping, s.damping_rot],
              outputs=[s.x, s.v, s.w, s.q, s.step, s.time, s.rebuild, s.stale, s.v_half, s.w_half],
              device=m.device)


def eval_verlet_kick(kernel, model, state) -> None:
    """Complete a velocity-Verlet step of `state` with the new forces (`verlet_kick_kernel`)."""
    m, s = model, state
    wp.launch(kernel, dim=m.n_particles,
              inputs=[m.inv_mass, m.inv_inertia, m.world, m.gravity, m.dt, s.force, s.torque, s.active, s.v_half,
                      s.w_half],
              outputs=[s.v, s.w], device=m.device)
