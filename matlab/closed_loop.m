function r = closed_loop(s, ode_options)
%CLOSED_LOOP  Simulate the sampled PID loop of the two-link arm.
%   r = CLOSED_LOOP(s) runs the scenario struct s (see PAPER_SCENARIO);
%   r = CLOSED_LOOP(s, ode_options) passes an odeset struct to ode45
%   (default: RelTol 1e-9, AbsTol 1e-11).
%
%   At each sample t_k = (k-1)*dt the controller reads the measured angles
%   and the reference at t_k, computes the torque and holds it over
%   [t_k, t_k+1], and ode45 integrates the arm over that interval alone, as
%   the paper does. Histories have one row per sample (the layout of
%   ode45's output): r.t (n x 1), r.x (n x 4), r.q_des and r.tau (n x 2),
%   the hand r.xe, r.ye and its reference r.xe_d, r.ye_d (n x 1), and the
%   circle-phase (t >= circle_start) error r.circle_rms, r.circle_max (m).
%
%   Python: twolink_lib.simulate(paper_scenario(), engine="reference")

if nargin < 2
    ode_options = odeset('RelTol', 1e-9, 'AbsTol', 1e-11);
end
n = round(s.t_final/s.dt) + 1;
t = (0:n-1)'*s.dt;                       % integers times dt: exactly n samples

[xe_d, ye_d] = reference_path(t, s.path);
q_des = inverse_kinematics(xe_d, ye_d, s.arm.L1, s.arm.L2, s.elbow);
q_des = unwrap(q_des);                   % no 2*pi jumps along time

pid.kp = s.kp;
pid.ki = s.ki;
pid.kd = s.kd;
pid.dt = s.dt;
pid.limit = s.torque_limit;
pid.integral = [0; 0];
pid.previous_error = [0; 0];             % e_(-1) = 0: the first D is e_0/dt

x = zeros(n, 4);                         % preallocated, one row per sample
tau = zeros(n, 2);
x(1, :) = s.x0';
for k = 1:n
    e = q_des(k, :)' - x(k, 1:2)';
    [u, pid] = pid_step(pid, e);
    tau(k, :) = u';
    if k == n
        break                            % the last torque is computed, never applied
    end
    [~, X] = ode45(@(tt, xx) arm_rhs(tt, xx, u, s.arm), [t(k), t(k+1)], x(k, :)', ode_options);
    x(k+1, :) = X(end, :);
end

[xe, ye] = forward_kinematics(x(:, 1:2), s.arm);
distance = hypot(xe - xe_d, ye - ye_d);
on_circle = t >= s.path.circle_start - 1e-9;

r.t = t;
r.x = x;
r.q_des = q_des;
r.tau = tau;
r.xe = xe;
r.ye = ye;
r.xe_d = xe_d;
r.ye_d = ye_d;
r.circle_rms = sqrt(mean(distance(on_circle).^2));
r.circle_max = max(distance(on_circle));
end
