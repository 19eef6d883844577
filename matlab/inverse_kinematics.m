function q = inverse_kinematics(x, y, L1, L2, s)
%INVERSE_KINEMATICS  Joint angles that put the end effector at (x, y).
%   q = INVERSE_KINEMATICS(x, y, L1, L2, s) for column vectors x and y (m)
%   returns one row [theta1, theta2] (rad) per point. s picks the branch:
%   s = +1 gives theta2 >= 0 (the paper's elbow "down"), s = -1 the other.
%   The sign enters theta2 only: theta1 must not apply it a second time.
%
%   Python: twolink_lib.inverse_kinematics(x, y, arm, elbow="down")

D = (x.^2 + y.^2 - L1^2 - L2^2) / (2*L1*L2);
if any(abs(D) > 1 + 1e-12)
    error('inverse_kinematics:unreachable', ...
          'a target is out of reach: the arm reaches from %g m to %g m', abs(L1 - L2), L1 + L2);
end
D = min(max(D, -1), 1);          % round-off at full stretch must not make sqrt complex
q2 = atan2(s*sqrt(1 - D.^2), D);
q1 = atan2(y, x) - atan2(L2*sin(q2), L1 + L2*cos(q2));
q = [q1, q2];
end
