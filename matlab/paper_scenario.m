function s = paper_scenario()
%PAPER_SCENARIO  The course's canonical closed-loop scenario, as a struct.
%   s = PAPER_SCENARIO() holds the paper's arm (Table 1), its start at rest
%   straight up, the line-dwell-circle path, elbow "down" (s.elbow = +1,
%   theta2 >= 0) and the discrete PID: dt = 0.01 s, Kp = (20, 20),
%   Ki = (40, 40), Kd = (2, 0.1), torques clipped to +-10 N m.
%
%   Python: twolink_lib.paper_scenario()

s.arm = paper_arm();
s.x0 = [pi/2; 0; 0; 0];             % [theta1; theta2; dtheta1; dtheta2]
s.path.start = [0, 0.5];
s.path.centre = [0.1, 0.2];
s.path.radius = 0.1;
s.path.line_end = 4;
s.path.circle_start = 5;
s.path.period = 4;
s.path.start_angle = 0;
s.elbow = +1;
s.dt = 0.01;
s.t_final = 10;
s.kp = [20; 20];
s.ki = [40; 40];
s.kd = [2; 0.1];
s.torque_limit = 10;
end
