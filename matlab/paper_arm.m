function arm = paper_arm()
%PAPER_ARM  The two-link arm of the paper's Table 1, as a struct (SI units).
%   arm = PAPER_ARM() returns link lengths L1, L2 (m), centre-of-mass
%   distances r1, r2 (m), masses m1, m2 (kg), inertias about the centres of
%   mass I1, I2 (kg m^2, a slender rod: m L^2/12), viscous damping b1, b2
%   (N m s/rad) and gravity g (m/s^2), acting along -y.
%
%   Python: twolink_lib.PAPER_ARM (an ArmParams).

arm.L1 = 0.25;
arm.L2 = 0.25;
arm.r1 = 0.125;
arm.r2 = 0.125;
arm.m1 = 0.5;
arm.m2 = 0.5;
arm.I1 = arm.m1*arm.L1^2/12;
arm.I2 = arm.m2*arm.L2^2/12;     % m2 and L2: the paper's script uses m1 and L1 here
arm.b1 = 0.1;
arm.b2 = 0.1;
arm.g = 9.81;
end
