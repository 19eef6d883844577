function M = mass_matrix(q, arm)
%MASS_MATRIX  The 2x2 mass (inertia) matrix M(q) of the two-link arm.
%   M = MASS_MATRIX(q, arm) for joint angles q = [theta1; theta2] (rad).
%   Only theta2 matters. M is symmetric positive definite, in kg m^2.
%
%   Python: twolink_lib.mass_matrix(q, arm)

h = arm.m2*arm.L1*arm.r2*cos(q(2));
d = arm.I2 + arm.m2*arm.r2^2;
a = arm.I1 + arm.m1*arm.r1^2 + arm.m2*arm.L1^2 + d;
M = [a + 2*h, d + h;
     d + h,   d];
end
