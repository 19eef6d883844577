function [u, pid] = pid_step(pid, e)
%PID_STEP  One sample of the paper's discrete PID, one entry per joint.
%   [u, pid] = PID_STEP(pid, e) takes the error e = q_des - q at t_k (a
%   column) and the controller struct pid (gains kp, ki, kd as columns,
%   sample time dt, output limit, and its state: integral, previous_error,
%   both zero before the first sample). It returns the clipped output u
%   and the updated struct:
%       E_k = E_(k-1) + e_k dt
%       D_k = (e_k - e_(k-1)) / dt
%       u_k = clip(Kp e_k + Ki E_k + Kd D_k, -limit, limit)   (no anti-windup)
%
%   Python: twolink_lib.PID(kp, ki, kd, dt, limit).step(q_des, q)

pid.integral = pid.integral + e*pid.dt;
derivative = (e - pid.previous_error)/pid.dt;
u = pid.kp.*e + pid.ki.*pid.integral + pid.kd.*derivative;
u = min(max(u, -pid.limit), pid.limit);
pid.previous_error = e;
end
