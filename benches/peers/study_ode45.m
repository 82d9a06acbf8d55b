% The study's "LIPM ankle" and "LIPPFM ankle+hip" recovery maps in GNU Octave with ode45, standing
% in for the paper's MATLAB (benches/run.sh, BENCHMARKS.md).
%
% Same grid, run, controller and criteria as src/study, src/run.rs and src/strategy/balance.rs
% (study.c maps them line by line): the controller is sampled every 1 ms and held over the step
% (zero-order hold), so ode45 integrates each 1 ms control interval, with every running grid
% point of the map in one state vector (RelTol 1e-10, AbsTol 1e-12: as close to the exact
% solution as our RK4); points leave once recovered or fallen.
%
%   octave-cli -q study_ode45.m [REPS] [X0:V0,X0:V0,...]
% prints one JSON line per map: recovered count, 0/1 outcomes in x0-major order (or in the order
% of the X0:V0 points given, a quick run of only those), median seconds.
1;

function p = params()
  p.zc = 0.45; p.g = 9.81; p.m = 7.0 + 1.5 + 1.5 + 0.5; p.inertia = 0.08;
  p.tau_max = 5.0; p.theta_max = 0.6; p.k = 2.0; p.return_omega = 3.0;
  p.rest_tol = 1e-3; p.dt = 1e-3; p.horizon = 10.0; p.z_min = 0.40; p.z_max = 0.50;
  p.foot = 0.10;
  p.cop_min = -0.05; p.cop_max = p.foot - 0.05; p.centre = 0.5 * (p.cop_min + p.cop_max);
  p.omega = sqrt(p.g / p.zc); p.w2 = p.g / p.zc; p.mg = p.m * p.g;
end

function v = clampv(v, lo, hi)
  v = min(max(v, lo), hi);
end

function d = rhs(y, cop, tau, hip, p, w)
  s = reshape(y, [], w);
  d = zeros(size(s));
  d(:, 1) = s(:, 2);
  if hip
    d(:, 2) = p.w2 * (s(:, 1) - cop) - tau / (p.m * p.zc);
    d(:, 3) = s(:, 4);
    d(:, 4) = tau / p.inertia;
  else
    d(:, 2) = p.w2 * (s(:, 1) - cop);
  end
  d = d(:);
end

function [cop, tau, bang] = control(s, bang, hip, p)
  xi = s(:, 1) + s(:, 2) / p.omega;
  c_star = xi + p.k * (xi - p.centre);
  cop = clampv(c_star, p.cop_min, p.cop_max);
  tau = zeros(size(cop));
  if ~hip
    return;
  end
  theta = s(:, 3); rate = s(:, 4);
  a0 = 0; b = 1 / p.inertia;
  emergency = xi > p.cop_max | xi < p.cop_min;
  start = emergency & bang == 0;
  bang(start) = 2 * (xi(start) > p.cop_max) - 1;
  w = p.return_omega;
  servo = (-(w * w) * theta - 2 * w * rate - a0) / b;
  margin = max(min(p.cop_max - xi, xi - p.cop_min), 0);
  servo = min(max(servo, -0.5 * margin * p.mg), 0.5 * margin * p.mg);
  desired = clampv(servo, -p.tau_max, p.tau_max);
  desired(bang ~= 0) = p.tau_max * bang(bang ~= 0);
  % One-step look-ahead braking (limit_braking).
  acc = a0 + b * desired;
  rate1 = rate + acc * p.dt;
  angle1 = theta + rate * p.dt + 0.5 * acc * p.dt * p.dt;
  dir = 2 * (rate1 > 0) - 1;
  brake = -dir * p.tau_max;
  decel = -(a0 + b * brake) .* dir;
  room = p.theta_max * (1 - 1e-4) - dir .* angle1;
  must = (decel <= 0 | room <= 0 | rate1 .* rate1 ./ (2 * decel) >= room) & rate1 ~= 0;
  stop = (-rate / p.dt - a0) / b;
  use_stop = must & abs(stop) <= p.tau_max & (stop - desired) .* dir <= 0;
  tau = desired;
  tau(must) = brake(must);
  tau(use_stop) = stop(use_stop);
  bang(bang ~= 0 & use_stop) = 0;
  % The rest of the bang-bang and the CoP landing the capture point on the foot centre.
  d = bang; alpha = b * p.tau_max;
  a = d .* theta; r = d .* rate;
  r1 = sqrt(max(alpha * (p.theta_max - a) + 0.5 * r .* r, 0));
  t1 = (r1 - r) / alpha; t2 = r1 / alpha;
  late = r1 < r;
  t1(late) = 0; t2(late) = max(r(late), 0) / alpha;
  total = t1 + t2;
  shift = d * p.tau_max / p.mg;
  e1 = exp(-p.omega * t1); e = exp(-p.omega * total);
  i = shift .* ((1 - e1) - (e1 - e));
  grow = 1 ./ e;
  landing = (grow .* (xi - i) - p.centre) ./ (grow - 1);
  cop = clampv(c_star - tau / p.mg, p.cop_min, p.cop_max);
  use = bang ~= 0 & total >= p.dt;
  cop(use) = clampv(landing(use), p.cop_min, p.cop_max);
end

function out = assess(s, cop, tau, hip, p)
  x = s(:, 1); xd = s(:, 2);
  cmp = cop; reach = 1e-9;
  if hip
    cmp = cop + tau / (p.m * p.g); reach = 1e-9 + p.tau_max / (p.m * p.g);
  end
  xi = x + xd / p.omega;
  fallen = ~all(isfinite(s), 2);
  if hip
    fallen = fallen | abs(s(:, 3)) > p.theta_max + 1e-7;
  end
  if 0 < (p.z_min - p.zc) - 1e-9 || 0 > (p.z_max - p.zc) + 1e-9
    fallen(:) = true;
  end
  fallen = fallen | xi > p.cop_max + reach | xi < p.cop_min - reach;
  fallen = fallen | abs(x - 0.5 * (p.cop_min + p.cop_max)) > 0.25 + 0.5 * p.foot;
  rest = abs(xd) <= p.rest_tol & abs(x - cmp) <= p.rest_tol / p.omega & ...
         p.cop_min - 1e-12 <= xi & xi <= p.cop_max + 1e-12 & p.cop_min <= x & x <= p.cop_max;
  if hip
    rest = rest & abs(s(:, 4)) <= p.rest_tol;
  end
  out = zeros(size(x));          % 0 running, 1 recovered, 2 fallen
  out(rest) = 1;
  out(fallen) = 2;
end

function outcome = recovery_map(pts, hip, p)
  w = 2 + 2 * hip;
  n = rows(pts);
  s = zeros(n, w); s(:, 1:2) = pts;
  bang = zeros(n, 1);
  [cop, tau] = control(s, bang, hip, p);
  outcome = assess(s, cop, tau, hip, p);
  live = find(outcome == 0);
  s = s(live, :); bang = bang(live);
  % MaxStep: ode45's default is a tenth of the interval, ten steps where one meets the tolerance.
  opts = odeset('RelTol', 1e-10, 'AbsTol', 1e-12, 'MaxStep', p.dt, 'Refine', 1);
  for k = 0:ceil(p.horizon / p.dt)
    if isempty(live)
      break;
    end
    [cop, tau, bang] = control(s, bang, hip, p);
    [~, y] = ode45(@(t, y) rhs(y, cop, tau, hip, p, w), [0 p.dt], s(:), opts);
    s = reshape(y(end, :), [], w);
    s(abs(s) < 1e-150) = 0;
    now = assess(s, cop, tau, hip, p);
    done = now ~= 0;
    if any(done)
      outcome(live(done)) = now(done);
      live = live(~done); s = s(~done, :); bang = bang(~done);
    end
  end
end

function pts = axis_points(lo, hi, step)
  n = floor((hi - lo) / step + 1e-9);
  pts = round((lo + (0:n) * step) * 1e12) / 1e12;
  pts(pts == 0) = 0;
end

args = argv();
reps = 3;
if numel(args) >= 1
  reps = max(1, str2double(args{1}));
end
xs = axis_points(-0.2, 0.2, 0.02); vs = axis_points(-0.5, 0.5, 0.1);
[V, X] = meshgrid(vs, xs);         % x0-major order: all velocities of the first x0 first
pts = [reshape(X.', [], 1), reshape(V.', [], 1)];
if numel(args) >= 2
  pts = reshape(str2double(strsplit(args{2}, {',', ':'})), 2, []).';
end
p = params();
names = {'lipm ankle', 'lippfm ankle+hip'};
for hip = 0:1
  secs = zeros(reps, 1);
  for r = 1:reps
    t0 = tic;
    outcome = recovery_map(pts, hip, p);
    secs(r) = toc(t0);
  end
  ok = outcome == 1;
  bits = char('0' + ok');
  printf('{"peer": "octave-ode45", "map": "%s", "runs": %d, "recovered": %d, "seconds": %.6g, "reps": %d, "outcomes": "%s"}\n', ...
         names{hip + 1}, rows(pts), sum(ok), median(secs), reps, bits);
  fflush(stdout);
end
