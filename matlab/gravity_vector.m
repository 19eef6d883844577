function G = gravity_vector(q, arm)
%GRAVITY_VECTOR  Gravity torques G(q) = dV/dq (N m), gravity along -y.
%   G = GRAVITY_VECTOR(q, arm) for joint angles q = [theta1; theta2] (rad),
%   theta1 from the +x axis, theta2 relative to link 1.
%
%   Python: twolink_lib.gravity_vector(q, arm)

g2 = arm.m2*arm.r2*arm.g*cos(q(1) + q(2));
g1 = (arm.m1*arm.r1 + arm.m2*arm.L1)*arm.g*cos(q(1)) + g2;
G = [g1; g2];
end
