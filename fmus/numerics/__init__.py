"""Pure numerics of the Vereniki suite: numpy only, carried inside every FMU.

Modules: :mod:`.parameters` (validated parameter sets), :mod:`.platform` (the nominal platform's
numbers), :mod:`.kinematics`, :mod:`.geometry` (the control matrix B), :mod:`.hydrodynamics`,
:mod:`.environment`, :mod:`.jets`, :mod:`.sensors` and :mod:`.plant` (the platform model's
state, step and outputs); :mod:`.dp_control` (what every controller shares: inputs, outputs,
estimated model, state estimate), :mod:`.observer` (the EKF), :mod:`.backstepping`,
:mod:`.pid` and the MPC (:mod:`.mpc`, :mod:`.model_based_mpc`) controllers;
:mod:`.allocation` (allocation and TUL); :mod:`.closed_loop` (the system as a plain loop);
:mod:`.capability` (the static DP capability: the strongest sea the jets can balance).
Nothing here imports pythonfmu, fmpy or the orchestrator; the MPC's QP solver (OSQP) is the one
package beyond numpy, imported only when an MPC is built.

Convention: the per-step paths run on Python floats (tiny numpy arrays cost more than their
arithmetic). Each formula has one scalar core on floats — named ``…_scalar``, or ``…_load`` /
``…_rows`` for loads and Jacobians (:func:`.hydrodynamics.drag_load`) — and the array function
of the same formula (the public API the tests check) is a thin adapter over it.
"""
