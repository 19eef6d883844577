function dx = arm_rhs(~, x, tau, arm)
%ARM_RHS  State derivative of the arm for ode45, torque held constant.
%   dx = ARM_RHS(t, x, tau, arm) (t is unused: the torque is held) with state x = [theta1; theta2; dtheta1; dtheta2]
%   and joint torques tau = [tau1; tau2] (N m) solves
%       M(q) ddq = tau - C(q, dq) dq - G(q) - B dq
%   for ddq and returns dx = [dq; ddq]. Use it as
%       [t, X] = ode45(@(t, x) arm_rhs(t, x, tau, arm), [t0 t1], x0);
%
%   Python: twolink_lib.state_derivative(t, x, tau, arm)

q = x(1:2);
dq = x(3:4);
B = diag([arm.b1, arm.b2]);
rhs = tau - coriolis_matrix(q, dq, arm)*dq - gravity_vector(q, arm) - B*dq;
ddq = mass_matrix(q, arm) \ rhs;
dx = [dq; ddq];
end
