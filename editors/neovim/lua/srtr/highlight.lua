--- Default looks for the server's semantic token modifiers on parameters:
--- `repairable` (a repair may change it) underlined in a green of the
--- colourscheme, `unrepairable` in italics and the colour of comments.
---
--- Every group is defined with `default = true`, so a colourscheme or the
--- user's config that defines one wins; the defaults are computed again on
--- `ColorScheme`. Neovim looks a group up from the most specific name down
--- (`@lsp.typemod.parameter.repairable.rsm`, …, `@lsp.mod.repairable`), so
--- defining the general names covers the `.rsm` ones. Neovim 0.7 has no
--- semantic tokens and rejects `@` in group names: nothing is defined there.

local M = {}

--- The foreground of `name` with links followed, as {gui, cterm}.
local function colours_of(name)
  if vim.api.nvim_get_hl then
    local hl = vim.api.nvim_get_hl(0, { name = name, link = false })
    return hl.fg, hl.ctermfg
  end
  local ok, gui = pcall(vim.api.nvim_get_hl_by_name, name, true)
  local ok_cterm, cterm = pcall(vim.api.nvim_get_hl_by_name, name, false)
  return ok and gui.foreground or nil, ok_cterm and cterm.foreground or nil
end

local function first_colours(names)
  for _, name in ipairs(names) do
    local fg, ctermfg = colours_of(name)
    if fg ~= nil or ctermfg ~= nil then
      return fg, ctermfg
    end
  end
  return nil, nil
end

--- The group names and what they look like; the `@lsp` ones link to the
--- two `Srtr` groups, so overriding those two restyles every name.
M.links = {
  ['@lsp.mod.repairable'] = 'SrtrRepairable',
  ['@lsp.mod.unrepairable'] = 'SrtrUnrepairable',
  ['@lsp.typemod.parameter.repairable'] = 'SrtrRepairable',
  ['@lsp.typemod.parameter.unrepairable'] = 'SrtrUnrepairable',
}

function M.define()
  if vim.fn.has('nvim-0.8') == 0 then
    return
  end
  local green, green_cterm = first_colours({ 'DiagnosticOk', 'String' })
  vim.api.nvim_set_hl(0, 'SrtrRepairable', {
    default = true,
    underline = true,
    fg = green,
    sp = green,
    ctermfg = green_cterm,
  })
  local grey, grey_cterm = first_colours({ 'Comment' })
  vim.api.nvim_set_hl(0, 'SrtrUnrepairable', {
    default = true,
    italic = true,
    fg = grey,
    ctermfg = grey_cterm,
  })
  for name, target in pairs(M.links) do
    vim.api.nvim_set_hl(0, name, { default = true, link = target })
  end
end

function M.setup()
  M.define()
  vim.api.nvim_create_autocmd('ColorScheme', {
    group = vim.api.nvim_create_augroup('srtr.highlight', { clear = true }),
    desc = 'srtr: default highlights of repairable and unrepairable parameters',
    callback = M.define,
  })
end

return M
