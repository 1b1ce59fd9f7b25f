" Vim filetype plugin for the MARIE plan language: comments, formatting
" through `marie fmt -`, and `:make` through `marie check` into the quickfix list.
" Set g:marie_executable to the marie binary when it is not on the PATH.

if exists('b:did_ftplugin')
  finish
endif
let b:did_ftplugin = 1

let s:cpo_save = &cpo
set cpo&vim

let s:marie = get(g:, 'marie_executable', 'marie')

setlocal comments=s1:/*,mb:*,ex:*/,://
setlocal commentstring=//\ %s
setlocal formatoptions-=t formatoptions+=croql
setlocal suffixesadd=.macro,.plan
setlocal include=^\\s*import\\>
setlocal includeexpr=substitute(v:fname,'^\"\\\|\"$','','g')
setlocal expandtab shiftwidth=2 softtabstop=2

" `gq` pipes the lines through the formatter, which reads standard input.
let &l:formatprg = shellescape(s:marie) . ' fmt -'

" `:make` checks the current file; diagnostics look like
"   plan.plan:12:5: error: undeclared flag `batery_ok` [E0301]
" followed by the source line, a caret line, notes and help lines.
let &l:makeprg = shellescape(s:marie) . ' check %:S'
setlocal errorformat=%f:%l:%c:\ %trror:\ %m
setlocal errorformat+=%f:%l:%c:\ %tarning:\ %m
setlocal errorformat+=%f:%l:%c:\ %tote:\ %m
setlocal errorformat+=marie:\ %trror:\ %m
setlocal errorformat+=marie:\ %tarning:\ %m
setlocal errorformat+=%-G%.%#

" Formats the whole buffer, leaving it untouched (and the errors in the
" location list) when the formatter rejects it.
function! s:FormatBuffer() abort
  let output = systemlist(&l:formatprg, getline(1, '$'))
  if v:shell_error != 0
    " Diagnostics about standard input name `<stdin>`: they belong to this buffer.
    let efm = '<stdin>:%l:%c: %trror: %m,<stdin>:%l:%c: %tarning: %m,%-G%.%#'
    let items = getqflist({'lines': output, 'efm': efm}).items
    call map(items, 'extend(v:val, {"bufnr": ' . bufnr('%') . '})')
    call setloclist(0, items, 'r')
    call setloclist(0, [], 'a', {'title': 'marie fmt'})
    echohl ErrorMsg | echomsg 'marie fmt: the buffer has errors, see :lopen' | echohl None
    return
  endif
  if output !=# getline(1, '$')
    let view = winsaveview()
    silent keepjumps call deletebufline('%', len(output) + 1, '$')
    call setline(1, output)
    call winrestview(view)
  endif
endfunction

command! -buffer -bar MarieFormat call s:FormatBuffer()

let b:undo_ftplugin = 'setlocal comments< commentstring< formatoptions< suffixesadd< include<'
      \ . ' includeexpr< expandtab< shiftwidth< softtabstop< formatprg< makeprg< errorformat<'
      \ . ' | delcommand MarieFormat'

let &cpo = s:cpo_save
unlet s:cpo_save
