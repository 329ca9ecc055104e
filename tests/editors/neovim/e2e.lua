-- End-to-end test of `srtr lsp` with a real Neovim client (tests/neovim.rs
-- runs it). Works with Neovim 0.7.2 (Debian 12's package) and 0.11.
--
--   SRTR_BIN=target/debug/srtr SRTR_E2E_DIR=<copy of samples/fig3> \
--   SRTR_E2E_LOG=<log file> nvim --headless -u NONE -i NONE -n \
--     -c 'luafile tests/editors/neovim/e2e.lua'
--
-- It opens attacker.rsm, waits for the published diagnostics, breaks a name
-- and undoes it, hovers the residual, asks for the repair code action
-- (resolving it if the server deferred the edit), applies the edit and
-- writes the file; the Rust side then checks the new constant on disk. With
-- SRTR_E2E_SEMANTIC_TOKENS=1 (Neovim >= 0.9) it also checks the
-- repairability modifiers of the client-side semantic tokens. With
-- SRTR_E2E_RESOLVE=0 the client does not announce codeAction resolveSupport,
-- so the server must put the repair's edit in the action itself.
--
-- A Lua error does not end a headless Neovim: everything runs in xpcall,
-- a watchdog ends a hung run, and any failure exits through `cquit 1`.
-- Every step is appended to SRTR_E2E_LOG as one JSON line.

local bin = assert(os.getenv('SRTR_BIN'), 'SRTR_BIN: the srtr binary')
local dir = assert(os.getenv('SRTR_E2E_DIR'), 'SRTR_E2E_DIR: a copy of samples/fig3')
local log_path = assert(os.getenv('SRTR_E2E_LOG'), 'SRTR_E2E_LOG: where to write the log')
local check_tokens = os.getenv('SRTR_E2E_SEMANTIC_TOKENS') == '1'
local announce_resolve = os.getenv('SRTR_E2E_RESOLVE') ~= '0'
local WAIT_MS = 15000
local REPAIR_MS = 30000
local WATCHDOG_MS = 50000

local log_file = assert(io.open(log_path, 'w'))

local function log(event, data)
  local ok, line = pcall(vim.fn.json_encode, { event = event, data = data })
  if not ok then
    line = vim.fn.json_encode({ event = event, data = vim.inspect(data) })
  end
  log_file:write(line, '\n')
  log_file:flush()
end

local finished = false

local function fail(message)
  if finished then
    return
  end
  finished = true
  log('FAIL', message)
  io.stderr:write('e2e.lua: FAIL: ', tostring(message), '\n')
  log_file:close()
  vim.cmd('cquit 1')
end

local function check(condition, message, data)
  if not condition then
    error(message .. (data ~= nil and (': ' .. vim.inspect(data)) or ''), 2)
  end
end

-- Waits until `predicate` holds, or fails with `what`.
local function wait_for(what, predicate, ms)
  local ok = vim.wait(ms or WAIT_MS, predicate, 20)
  check(ok, 'timed out waiting for ' .. what)
end

local watchdog = (vim.uv or vim.loop).new_timer()
watchdog:start(WATCHDOG_MS, 0, vim.schedule_wrap(function()
  fail('watchdog: the test did not finish in ' .. WATCHDOG_MS .. ' ms')
end))

-- Every publishDiagnostics the server sends, by URI: the last one and the
-- whole history. The default handler still runs (vim.diagnostic is checked
-- too).
local published = {}
local history = {}

local function on_publish(err, result, ctx, config)
  log('publishDiagnostics', result)
  published[result.uri] = result
  history[#history + 1] = result
  return vim.lsp.diagnostic.on_publish_diagnostics(err, result, ctx, config)
end

local function codes(result, severity)
  local out = {}
  for _, d in ipairs(result and result.diagnostics or {}) do
    if severity == nil or d.severity == severity then
      out[#out + 1] = d.code
    end
  end
  return out
end

local function has(list, value)
  for _, v in ipairs(list) do
    if v == value then
      return true
    end
  end
  return false
end

-- The position of the first `needle` in the buffer (0-based line, UTF-16
-- column; the sample is ASCII), plus `shift` columns.
local function find(buf, needle, shift)
  for i, line in ipairs(vim.api.nvim_buf_get_lines(buf, 0, -1, true)) do
    local col = line:find(needle, 1, true)
    if col then
      return { line = i - 1, character = col - 1 + (shift or 0) }
    end
  end
  error('not in the buffer: ' .. needle)
end

-- The one answer of the one client to a request on `buf`.
local function request(buf, method, params, ms)
  log('request', { method = method, params = params })
  local answers, err = vim.lsp.buf_request_sync(buf, method, params, ms or WAIT_MS)
  check(answers ~= nil, method .. ' got no answer', err)
  local _, answer = next(answers)
  check(answer ~= nil, method .. ' got no answer from the client')
  log('response', { method = method, answer = answer })
  check(answer.err == nil and answer.error == nil, method .. ' failed', answer.err or answer.error)
  return answer.result
end

local function main()
  -- Every RPC message goes to the client's log (printed on failure).
  vim.lsp.set_log_level('debug')
  log('nvim', {
    version = vim.version(),
    semantic_tokens = check_tokens,
    resolve = announce_resolve,
    lsp_log = vim.lsp.get_log_path(),
  })
  local machine_path = dir .. '/attacker.rsm'
  local project_uri = vim.uri_from_fname(dir .. '/srtr.toml')

  vim.cmd('edit ' .. vim.fn.fnameescape(machine_path))
  local buf = vim.api.nvim_get_current_buf()
  vim.bo[buf].filetype = 'rsm'
  local machine_uri = vim.uri_from_bufnr(buf)
  local original = vim.api.nvim_buf_get_lines(buf, 0, -1, true)

  local exited = nil
  local capabilities = vim.lsp.protocol.make_client_capabilities()
  if not announce_resolve then
    capabilities.textDocument.codeAction.resolveSupport = nil
  end
  local progress = {}
  local config = {
    name = 'srtr',
    cmd = { bin, 'lsp' },
    root_dir = dir,
    capabilities = capabilities,
    handlers = {
      ['textDocument/publishDiagnostics'] = on_publish,
      ['$/progress'] = function(err, result, ctx, cfg)
        log('$/progress', result)
        progress[#progress + 1] = result.value.kind
        return vim.lsp.handlers['$/progress'](err, result, ctx, cfg)
      end,
    },
    on_exit = function(code, signal)
      exited = { code = code, signal = signal }
    end,
  }
  local client_id
  if vim.fn.has('nvim-0.10') == 1 then
    -- vim.lsp.start_client is deprecated from 0.11 on.
    client_id = vim.lsp.start(config, { bufnr = buf })
    check(client_id ~= nil, 'vim.lsp.start failed')
  else
    client_id = vim.lsp.start_client(config)
    check(client_id ~= nil, 'vim.lsp.start_client failed')
    check(vim.lsp.buf_attach_client(buf, client_id), 'vim.lsp.buf_attach_client failed')
  end
  wait_for('the server to initialize', function()
    local client = vim.lsp.get_client_by_id(client_id)
    return client ~= nil and client.initialized
  end)
  local client = vim.lsp.get_client_by_id(client_id)
  log('initialized', {
    server_capabilities = client.server_capabilities or client.resolved_capabilities,
    offset_encoding = client.offset_encoding,
    code_action_client = config.capabilities.textDocument.codeAction,
  })

  -- 1. The sample's diagnostics: one note on viewAng, no errors.
  wait_for('diagnostics of attacker.rsm', function()
    return published[machine_uri] ~= nil
  end)
  local initial = published[machine_uri]
  check(vim.deep_equal(codes(initial), { 'unrepairable-parameter' }),
    'attacker.rsm: expected only unrepairable-parameter', initial)
  local note = initial.diagnostics[1]
  check(note.severity == 3, 'unrepairable-parameter is information', note)
  check(note.range.start.line == find(buf, 'param viewAng').line,
    'unrepairable-parameter is on the line of viewAng', note)
  local shown = vim.diagnostic.get(buf)
  check(#shown == 1 and shown[1].severity == vim.diagnostic.severity.INFO,
    'vim.diagnostic shows the note', shown)

  -- 2. The project file's diagnostic, for srtr.toml's URI (not open here).
  wait_for('diagnostics of srtr.toml', function()
    return published[project_uri] ~= nil
  end)
  local project = published[project_uri]
  check(vim.deep_equal(codes(project), { 'violated-correction' }),
    'srtr.toml: expected violated-correction', project)
  local message = project.diagnostics[1].message
  check(vim.startswith(message,
      'correction violated: at run1 t=5 the machine returns `GOTO`, not `KICK`'),
    'the violated-correction message', message)

  -- 3. Break `maxDist &&` into `maxDis &&`: an unknown-name error comes.
  local use = find(buf, 'maxDist &&')
  vim.api.nvim_buf_set_text(buf, use.line, use.character, use.line, use.character + #'maxDist',
    { 'maxDis' })
  wait_for('an unknown-name error', function()
    return has(codes(published[machine_uri], 1), 'unknown-name')
  end)
  local error_diag
  for _, d in ipairs(published[machine_uri].diagnostics) do
    if d.code == 'unknown-name' then
      error_diag = d
    end
  end
  check(vim.startswith(error_diag.message, 'unknown name `maxDis`'), 'the unknown-name message',
    error_diag)
  check(vim.deep_equal(error_diag.range.start, use), 'the error is at the misspelt name',
    error_diag)
  wait_for('vim.diagnostic to show the error', function()
    return #vim.diagnostic.get(buf, { severity = vim.diagnostic.severity.ERROR }) == 1
  end)

  -- Undo: the text is back and the error goes.
  vim.cmd('silent undo')
  check(vim.deep_equal(vim.api.nvim_buf_get_lines(buf, 0, -1, true), original),
    'undo restores the text')
  wait_for('the error to go', function()
    local now = published[machine_uri]
    return #codes(now, 1) == 0 and vim.deep_equal(codes(now), { 'unrepairable-parameter' })
  end)
  wait_for('vim.diagnostic to drop the error', function()
    return #vim.diagnostic.get(buf, { severity = vim.diagnostic.severity.ERROR }) == 0
  end)
  -- The project's correction is evaluated again on the valid machine.
  wait_for('the violated correction to come back', function()
    return vim.deep_equal(codes(published[project_uri]), { 'violated-correction' })
  end)

  -- 4. Hover inside the transition: the residual at the selected timestep.
  local hover = request(buf, 'textDocument/hover', {
    textDocument = { uri = machine_uri },
    position = find(buf, 'return KICK'),
  })
  check(hover ~= nil and type(hover.contents) == 'table', 'a hover', hover)
  local markdown = hover.contents.value
  check(hover.contents.kind == 'markdown' and type(markdown) == 'string', 'a markdown hover', hover)
  check(markdown:find('run1 t=5: GOTO → GOTO, expected KICK ✗', 1, true) ~= nil,
    'the hover names the timestep and the violated correction', markdown)
  check(markdown:find('Residual', 1, true) ~= nil, 'the hover shows the residual', markdown)
  check(markdown:find('40 < maxDist * 0.49999999999999994', 1, true) ~= nil,
    'the residual keeps maxDist symbolic', markdown)

  -- 5. Semantic tokens in the client (Neovim >= 0.9 only).
  if check_tokens then
    local st = vim.lsp.semantic_tokens
    check(st ~= nil and st.get_at_pos ~= nil, 'this Neovim has vim.lsp.semantic_tokens')
    local function modifiers_at(needle, shift)
      local pos = find(buf, needle, shift)
      local found
      wait_for('semantic tokens at ' .. needle, function()
        local tokens = st.get_at_pos(buf, pos.line, pos.character)
        if tokens and #tokens > 0 then
          found = tokens
          return true
        end
        return false
      end)
      log('semantic tokens', { needle = needle, tokens = found })
      return found[1].modifiers or {}
    end
    local declared = modifiers_at('maxDist = 80')
    check(declared.repairable and not declared.unrepairable, 'maxDist is repairable', declared)
    local used = modifiers_at('maxDist &&')
    check(used.repairable, 'every use of maxDist is repairable', used)
    local view = modifiers_at('viewAng = ')
    check(view.unrepairable and not view.repairable, 'viewAng is unrepairable', view)
  end

  -- 6. The repair code action at the transition.
  local at = find(buf, 'transition')
  local actions = request(buf, 'textDocument/codeAction', {
    textDocument = { uri = machine_uri },
    range = { start = at, ['end'] = at },
    context = { diagnostics = {} },
  })
  check(type(actions) == 'table', 'code actions', actions)
  local repair
  for _, action in ipairs(actions) do
    if action.title == 'Repair parameters from 1 correction' then
      repair = action
    end
  end
  check(repair ~= nil, 'the repair action is offered', actions)
  check(repair.kind == 'refactor.rewrite.repair', 'the repair action kind', repair)
  -- The server computes the edit only when resolved for a client that
  -- announces resolveSupport for `edit` (Neovim 0.7.2 does), and at once
  -- for any other client.
  local resolve_support = capabilities.textDocument.codeAction.resolveSupport
  local resolves = resolve_support ~= nil
    and vim.tbl_contains(resolve_support.properties or {}, 'edit')
  local path
  if resolves then
    check(repair.edit == nil, 'the edit waits for codeAction/resolve', repair)
    path = 'resolved'
    repair = request(buf, 'codeAction/resolve', repair, REPAIR_MS)
    check(repair ~= nil and repair.edit ~= nil, 'codeAction/resolve gives the edit', repair)
    wait_for('the repair progress to end', function()
      return progress[1] == 'begin' and progress[#progress] == 'end'
    end)
  else
    check(repair.edit ~= nil, 'without resolveSupport the action carries its edit', repair)
    path = 'inline'
  end
  log('repair action', { path = path, resolve_support = resolve_support, edit = repair.edit })

  published[project_uri] = nil
  published[machine_uri] = nil
  vim.lsp.util.apply_workspace_edit(repair.edit, 'utf-16')
  local after = vim.api.nvim_buf_get_lines(buf, 0, -1, true)
  local changed = {}
  for i = 1, math.max(#after, #original) do
    if after[i] ~= original[i] then
      changed[#changed + 1] = { line = i, before = original[i], after = after[i] }
    end
  end
  log('edited lines', changed)
  check(#changed == 1 and vim.startswith(changed[1].after, '  param maxDist = 80.'),
    'the edit changes only the maxDist line', changed)
  vim.cmd('silent write')
  check(not vim.bo[buf].modified, 'the buffer is written')

  -- The repaired machine satisfies the correction: its diagnostic goes, and
  -- the machine keeps only its note.
  wait_for('the violated correction to go', function()
    local now = published[project_uri]
    return now ~= nil and #now.diagnostics == 0
  end)
  wait_for('the diagnostics of the repaired machine', function()
    return published[machine_uri] ~= nil
  end)
  check(vim.deep_equal(codes(published[machine_uri]), { 'unrepairable-parameter' }),
    'the repaired machine has only its note', published[machine_uri])

  -- 7. Shut the server down; it exits cleanly.
  vim.lsp.stop_client(client_id)
  wait_for('the server to exit', function()
    return exited ~= nil
  end)
  log('server exited', exited)
  check(exited.code == 0 and (exited.signal or 0) == 0, 'the server exits with status 0', exited)

  finished = true
  watchdog:stop()
  log('PASS', { repair = path })
  log_file:close()
  vim.cmd('qall!')
end

local ok, err = xpcall(main, debug.traceback)
if not ok then
  fail(err)
end
