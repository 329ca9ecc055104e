-- What the Neovim end-to-end scripts (e2e.lua on samples/fig3, ros2.lua on
-- samples/ros2) share: the JSON log of every step (SRTR_E2E_LOG), checks
-- that fail with what was seen, waits, a watchdog that ends a hung run, the
-- diagnostics and progress the server sends, and requests to the client.
--
--   local t = dofile(<this file>)
--   t.run(function() ... t.pass({ ... }) end)
--
-- A Lua error does not end a headless Neovim: `run` calls the script in
-- xpcall, and any failure exits through `cquit 1`.

local M = {}

M.WAIT_MS = 15000
M.REPAIR_MS = 30000
local WATCHDOG_MS = 50000

local log_path = assert(os.getenv('SRTR_E2E_LOG'), 'SRTR_E2E_LOG: where to write the log')
local log_file = assert(io.open(log_path, 'w'))
local started = (vim.uv or vim.loop).hrtime()
local finished = false

-- One JSON line: the event, its data, and the milliseconds since the start.
function M.log(event, data)
  local ms = math.floor(((vim.uv or vim.loop).hrtime() - started) / 1e6)
  local ok, line = pcall(vim.fn.json_encode, { event = event, data = data, ms = ms })
  if not ok then
    line = vim.fn.json_encode({ event = event, data = vim.inspect(data), ms = ms })
  end
  log_file:write(line, '\n')
  log_file:flush()
end
local log = M.log

function M.fail(message)
  if finished then
    return
  end
  finished = true
  log('FAIL', message)
  io.stderr:write('e2e: FAIL: ', tostring(message), '\n')
  log_file:close()
  vim.cmd('cquit 1')
end

function M.check(condition, message, data)
  if not condition then
    error(message .. (data ~= nil and (': ' .. vim.inspect(data)) or ''), 2)
  end
end
local check = M.check

-- Waits until `predicate` holds, or fails with `what`.
function M.wait_for(what, predicate, ms)
  local ok = vim.wait(ms or M.WAIT_MS, predicate, 20)
  check(ok, 'timed out waiting for ' .. what)
end

local watchdog = (vim.uv or vim.loop).new_timer()
watchdog:start(WATCHDOG_MS, 0, vim.schedule_wrap(function()
  M.fail('watchdog: the test did not finish in ' .. WATCHDOG_MS .. ' ms')
end))

-- Every publishDiagnostics the server sends, by URI: the last one. The
-- default handler still runs (vim.diagnostic is checked too). The plugin
-- sets no handlers, so the client falls back to these global ones.
M.published = {}
local default_publish = vim.lsp.handlers['textDocument/publishDiagnostics']
vim.lsp.handlers['textDocument/publishDiagnostics'] = function(err, result, ctx, config)
  log('publishDiagnostics', result)
  M.published[result.uri] = result
  return default_publish(err, result, ctx, config)
end
-- The kinds (`begin`, `report`, `end`) of every $/progress, in order.
M.progress = {}
local default_progress = vim.lsp.handlers['$/progress']
vim.lsp.handlers['$/progress'] = function(err, result, ctx, config)
  log('$/progress', result)
  M.progress[#M.progress + 1] = result.value.kind
  return default_progress(err, result, ctx, config)
end

-- The codes of a publishDiagnostics, of one severity or all.
function M.codes(result, severity)
  local out = {}
  for _, d in ipairs(result and result.diagnostics or {}) do
    if severity == nil or d.severity == severity then
      out[#out + 1] = d.code
    end
  end
  return out
end

function M.has(list, value)
  for _, v in ipairs(list) do
    if v == value then
      return true
    end
  end
  return false
end

-- The position of the first `needle` in the buffer (0-based line, UTF-16
-- column; the samples are ASCII), plus `shift` columns.
function M.find(buf, needle, shift)
  for i, line in ipairs(vim.api.nvim_buf_get_lines(buf, 0, -1, true)) do
    local col = line:find(needle, 1, true)
    if col then
      return { line = i - 1, character = col - 1 + (shift or 0) }
    end
  end
  error('not in the buffer: ' .. needle)
end

-- The one answer of the one client to a request on `buf`.
function M.request(buf, method, params, ms)
  log('request', { method = method, params = params })
  local answers, err = vim.lsp.buf_request_sync(buf, method, params, ms or M.WAIT_MS)
  check(answers ~= nil, method .. ' got no answer', err)
  local _, answer = next(answers)
  check(answer ~= nil, method .. ' got no answer from the client')
  log('response', { method = method, answer = answer })
  check(answer.err == nil and answer.error == nil, method .. ' failed', answer.err or answer.error)
  return answer.result
end

function M.messages()
  return vim.fn.execute('messages')
end

-- Waits for `needle` in :messages, where the plugin's commands echo.
function M.wait_for_message(needle, ms)
  M.wait_for('the message ' .. needle, function()
    return M.messages():find(needle, 1, true) ~= nil
  end, ms)
  log('message', needle)
end

function M.buffer_named(path)
  for _, b in ipairs(vim.api.nvim_list_bufs()) do
    if vim.api.nvim_buf_get_name(b) == path then
      return b
    end
  end
  return nil
end

-- The markdown of the hover at `return KICK` (inside the transition of
-- both samples' attacker).
function M.hover_markdown(buf, uri)
  local hover = M.request(buf, 'textDocument/hover', {
    textDocument = { uri = uri },
    position = M.find(buf, 'return KICK'),
  })
  check(hover ~= nil and type(hover.contents) == 'table', 'a hover', hover)
  check(hover.contents.kind == 'markdown' and type(hover.contents.value) == 'string',
    'a markdown hover', hover)
  return hover.contents.value
end

-- The code action titled `title` at the first `needle` of `buf`.
function M.code_action(buf, uri, needle, title)
  local at = M.find(buf, needle)
  local actions = M.request(buf, 'textDocument/codeAction', {
    textDocument = { uri = uri },
    range = { start = at, ['end'] = at },
    context = { diagnostics = {} },
  })
  check(type(actions) == 'table', 'code actions', actions)
  for _, action in ipairs(actions) do
    if action.title == title then
      return action
    end
  end
  error('no code action ' .. title .. ': ' .. vim.inspect(actions))
end

-- The script reached its end: say so and quit Neovim with status 0.
function M.pass(data)
  finished = true
  watchdog:stop()
  log('PASS', data)
  log_file:close()
  vim.cmd('qall!')
end

function M.run(main)
  local ok, err = xpcall(main, debug.traceback)
  if not ok then
    M.fail(err)
  end
end

return M
