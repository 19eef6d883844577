function C = coriolis_matrix(q, dq, arm)
%CORIOLIS_MATRIX  Coriolis and centrifugal matrix C(q, dq), Christoffel form.
%   C = CORIOLIS_MATRIX(q, dq, arm) for angles q (rad) and rates dq (rad/s).
%   C*dq is a torque in N m. No friction: the damping B*dq is its own term
%   (the paper writes b1 and b2 on the diagonal of C instead).
%
%   Python: twolink_lib.coriolis_matrix(q, dq, arm)

h = arm.m2*arm.L1*arm.r2*sin(q(2));
C = [-h*dq(2), -h*(dq(1) + dq(2));
      h*dq(1),  0];
end
