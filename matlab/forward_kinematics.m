function [x, y] = forward_kinematics(q, arm)
%FORWARD_KINEMATICS  End-effector position (m) from joint angles (rad).
%   [x, y] = FORWARD_KINEMATICS(q, arm) for q of size n x 2, one row
%   [theta1, theta2] per sample; x and y are n x 1 columns.
%
%   Python: twolink_lib.forward_kinematics(q, arm)

x = arm.L1*cos(q(:, 1)) + arm.L2*cos(q(:, 1) + q(:, 2));
y = arm.L1*sin(q(:, 1)) + arm.L2*sin(q(:, 1) + q(:, 2));
end
