%PAPER_CLOSED_LOOP  The paper's closed loop in MATLAB or GNU Octave.
%   Run it from this folder: in MATLAB type  paper_closed_loop  at the
%   prompt; from a shell,  octave-cli paper_closed_loop.m  (14 to 16 s on the course's 2-core machine).
%   It simulates the course's canonical scenario (PAPER_SCENARIO) with one
%   ode45 call per 0.01 s control interval, prints the circle-phase error
%   and, if a display is available, plots the path and the torques.
%
%   Set these variables before running the script to change what it does:
%     csv_file = 'name.csv'   write t, theta1, theta2, dtheta1, dtheta2,
%                             tau1, tau2, xe, ye, xe_d, ye_d, one row per sample
%     show_plots = false      no figures (the course's tests set this)

if ~exist('show_plots', 'var')
    show_plots = usejava('desktop') || ~isempty(getenv('DISPLAY'));
end

scenario = paper_scenario();
started = tic;
result = closed_loop(scenario);
elapsed = toc(started);

fprintf('paper scenario, %d samples, one ode45 call per interval: %.1f s\n', numel(result.t), elapsed);
fprintf('circle phase: RMS error %.2f mm, max %.2f mm\n', 1e3*result.circle_rms, 1e3*result.circle_max);
saturated = find(any(abs(result.tau) >= scenario.torque_limit*(1 - 1e-12), 2));
fprintf('samples at the torque limit: %d (first at t = %.2f s)\n', numel(saturated), result.t(saturated(1)));

if exist('csv_file', 'var')
    table_out = [result.t, result.x, result.tau, result.xe, result.ye, result.xe_d, result.ye_d];
    fid = fopen(csv_file, 'w');
    fprintf(fid, 't,theta1,theta2,dtheta1,dtheta2,tau1,tau2,xe,ye,xe_d,ye_d\n');
    fprintf(fid, [repmat('%.17g,', 1, 10), '%.17g\n'], table_out');
    fclose(fid);
    fprintf('wrote %s\n', csv_file);
end

if show_plots
    figure;
    plot(result.xe_d, result.ye_d, '--', result.xe, result.ye);
    axis equal;
    xlabel('x (m)');
    ylabel('y (m)');
    legend('reference', 'end effector');
    title('The paper''s closed loop: line, dwell, circle');
    figure;
    stairs(result.t, result.tau);
    xlabel('t (s)');
    ylabel('torque (N m)');
    legend('\tau_1', '\tau_2');
end
