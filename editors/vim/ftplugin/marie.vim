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
" The layout of `marie fmt`: two spaces a level (let g:marie_recommended_style = 0 to keep yours).
if get(g:, 'marie_recommended_style', 1)
  setlocal expandtab shiftwidth=2 softtabstop=2
endif

" The formatter reads standard input. 'formatexpr' runs the same command but
" keeps the text as it is when the formatter finds an error (a plain filter
" would replace the lines by the error messages) and puts the errors in the
" location list; clear 'formatexpr' to have `gq` use 'formatprg' directly.
let &l:formatprg = shellescape(s:marie) . ' fmt -'
setlocal formatexpr=MarieFormatExpr()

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

" Replaces lines first..last by what the formatter makes of them; returns
" whether it could.
function! s:FormatLines(first, last) abort
  " Standard error goes to a file of its own: only standard output is code.
  let errors_file = tempname()
  let output = systemlist(&l:formatprg . ' 2>' . shellescape(errors_file),
        \ getline(a:first, a:last))
  let failed = v:shell_error != 0
  let errors = filereadable(errors_file) ? readfile(errors_file) : []
  call delete(errors_file)
  if failed
    let output = errors + output
    " Lines are numbered from the start of the text given to the formatter.
    let efm = '<stdin>:%l:%c: %trror: %m,<stdin>:%l:%c: %tarning: %m,%-G%.%#'
    let items = getqflist({'lines': output, 'efm': efm}).items
    call map(items, 'extend(v:val, {"bufnr": ' . bufnr('%') . ', "lnum": v:val.lnum + '
          \ . (a:first - 1) . '})')
    call setloclist(0, items, 'r')
    call setloclist(0, [], 'a', {'title': 'marie fmt'})
    echohl ErrorMsg
    echomsg 'marie fmt: ' . (empty(items) ? join(output, ' ') : 'the text has errors, see :lopen')
    echohl None
    return 0
  endif
  if output !=# getline(a:first, a:last)
    let view = winsaveview()
    let count = a:last - a:first + 1
    let kept = min([len(output), count])
    if len(output) < count
      silent keepjumps execute (a:first + kept) . ',' . a:last . 'delete _'
    elseif len(output) > count
      call append(a:last, output[kept :])
    endif
    if kept > 0
      call setline(a:first, output[: kept - 1])
    endif
    call winrestview(view)
  endif
  return 1
endfunction

function! MarieFormatExpr() abort
  " While typing, let Vim wrap comments by 'textwidth' itself.
  if mode() =~# '^[iR]'
    return 1
  endif
  call s:FormatLines(v:lnum, v:lnum + v:count - 1)
  return 0
endfunction

command! -buffer -bar MarieFormat call s:FormatLines(1, line('$'))

let b:undo_ftplugin = 'setlocal comments< commentstring< formatoptions< suffixesadd< include<'
      \ . ' expandtab< shiftwidth< softtabstop< formatprg< formatexpr< makeprg<'
      \ . ' errorformat<'
      \ . ' | delcommand MarieFormat'

let &cpo = s:cpo_save
unlet s:cpo_save
