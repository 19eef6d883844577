function [x, y] = reference_path(t, path)
%REFERENCE_PATH  The paper's hand reference: line, dwell, circle.
%   [x, y] = REFERENCE_PATH(t, path) at the times t (a column, s) for a path
%   struct with fields start ([x y], m), centre ([x y], m), radius (m),
%   line_end, circle_start and period (s) and start_angle (rad):
%     0 <= t <= line_end          a straight line at constant speed from start
%                                 to the circle's first point,
%     line_end < t <= circle_start  dwell at that point,
%     t > circle_start            counter-clockwise laps of the circle.
%
%   Python: twolink_lib.PAPER_PATH.position(t)

entry = path.centre + path.radius*[cos(path.start_angle), sin(path.start_angle)];
fraction = min(max(t/path.line_end, 0), 1);
x = path.start(1) + (entry(1) - path.start(1))*fraction;
y = path.start(2) + (entry(2) - path.start(2))*fraction;
on_circle = t > path.circle_start;
phase = path.start_angle + 2*pi*(t(on_circle) - path.circle_start)/path.period;
x(on_circle) = path.centre(1) + path.radius*cos(phase);
y(on_circle) = path.centre(2) + path.radius*sin(phase);
end
