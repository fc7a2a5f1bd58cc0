% place_compare(dir, rmax, check): see place_compare.sh.
function place_compare(dir, rmax, check)
  pkg load control
  warning('off', 'all');  % place warns of its NORM(F) condition on every call; the table shows it
  printf('| r | poles | rdesign pole error | place pole error | rdesign coefficients ms | place ms | max rel. |K - coefficients| | kappa(V) |\n');
  printf('|---|---|---|---|---|---|---|---|\n');
  failed = false;
  for r = 1:rmax
    result = jsondecode(fileread(sprintf('%s/result_%d.json', dir, r)));
    m = result.modal;
    A = m.A(:); B = m.B(:); phi = m.phi_e(:); h = m.h; l = m.length;
    n = 2 * r + 3;
    % x = [theta, theta', q_1..q_r, q_1'..q_r', v2]; u = theta''.
    A0 = zeros(n); B0 = zeros(n, 1);
    A0(1, 2) = 1; B0(2) = 1;
    for j = 1:r
      A0(2 + j, 2 + r + j) = 1;
      A0(2 + r + j, 1) = -B(j) * h;
      A0(2 + r + j, 2 + j) = -A(j);
      B0(2 + r + j) = -B(j);
    end
    A0(n, 1) = 1; A0(n, 3:2 + r) = phi' / l;
    p = result.poles(:, 1) + 1i * result.poles(:, 2);
    c = result.coefficients;
    K_ours = [c.pb0, c.p0, c.pb(:)', c.p(:)', c.k];
    reps = 20;
    err_ours = result.verification.max_pole_error;
    try
      tic; for k = 1:reps, K = place(A0, B0, p); end; t_place = toc / reps * 1e3;
    catch err
      % SB01BD refuses some pole sets (e.g. a complex pair where its deflation has a real
      % eigenvalue left): a limitation of the generic method, reported, not a failure of ours.
      printf('| %d | %d | %.1e | place failed: %s | %.3f | - | - | %.2g |\n', r, n, err_ours, ...
             strtok(err.message, '.'), result.timing_ms.coefficients, result.kappa_V);
      failed = failed || err_ours > 1e-6;
      continue;
    end
    err_place = pole_error(p, eig(A0 - B0 * K));
    gain_gap = max(abs(K(:)' - K_ours) ./ max(abs(K_ours), 1e-300));
    printf('| %d | %d | %.1e | %.1e | %.3f | %.3f | %.1e | %.2g |\n', r, n, err_ours, err_place, ...
           result.timing_ms.coefficients, t_place, gain_gap, result.kappa_V);
    % rdesign's poles must be placed; where place itself is accurate its K must equal ours.
    if err_ours > 1e-6 || (err_place < 1e-9 && gain_gap > 1e-6)
      failed = true;
    end
  end
  printf('(rdesign coefficients ms: timing_ms.coefficients of the run, one call of the explicit formulas and of the generic LU check; place ms: mean of %d calls)\n', reps);
  if check && failed
    exit(1);
  end
end

function worst = pole_error(wanted, got)
  % Greedy one-to-one matching by distance, worst relative error.
  worst = 0; used = false(size(got));
  d = abs(wanted(:) - got(:).');
  [~, order] = sort(d(:));
  done = false(size(wanted));
  for idx = order'
    [i, j] = ind2sub(size(d), idx);
    if done(i) || used(j), continue; end
    done(i) = true; used(j) = true;
    worst = max(worst, d(i, j) / abs(wanted(i)));
  end
end
