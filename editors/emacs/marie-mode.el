;;; marie-mode.el --- Major mode for the MARIE robot plan language -*- lexical-binding: t -*-

;; Version: 0.1
;; Package-Requires: ((emacs "27.1"))
;; Keywords: languages

;;; Commentary:

;; Editing support for MARIE plans (.plan), macro libraries (.macro) and
;; scripted worlds (.world): highlighting by the role a name has where it
;; stands (flags in conditions, operations in calls, enum values in
;; arguments), brace indentation, comments, imenu entries for missions,
;; macros, worlds, operations and named nodes, `marie check' through
;; `compile' and `marie fmt' on the buffer.

;;; Code:

(require 'cl-lib)
(require 'compile)
(require 'imenu)

(defgroup marie nil
  "Editing MARIE plans, macro libraries and worlds."
  :group 'languages
  :prefix "marie-")

(defcustom marie-executable "marie"
  "The marie program, used by `marie-check' and `marie-format-buffer'."
  :type 'string)

(defcustom marie-indent-offset 2
  "Columns of indentation per open brace or parenthesis."
  :type 'integer
  :safe #'integerp)

(defface marie-number-face '((t :inherit font-lock-constant-face))
  "Face for numbers.")
(defface marie-unit-face '((t :inherit font-lock-type-face))
  "Face for the unit after a number, as in `3 m' or `0.4 m/s'.")
(defface marie-label-face '((t :inherit font-lock-constant-face))
  "Face for node labels.")
(defface marie-operator-face '((t :inherit font-lock-builtin-face))
  "Face for `->', `|', `@' and `+'.")

(defconst marie--identifier "[A-Za-z_][A-Za-z0-9_]*")

(defconst marie--node-kinds '("and" "or" "action" "simple" "elementary"))
(defconst marie--units '("mission" "macro" "world"))
(defconst marie--declarations '("flags" "sensors" "enum" "operation"))
(defconst marie--clauses '("initial" "during" "final" "turn_on" "turn_off" "max_retries"
                          "concurrency" "max_replans" "timeout"))
(defconst marie--world-keywords '("init" "at" "on" "after"))

(defconst marie--reserved
  (append '("import" "true" "false") marie--node-kinds marie--units marie--declarations
          marie--clauses marie--world-keywords))

(defvar marie-mode-syntax-table
  (let ((table (make-syntax-table)))
    (modify-syntax-entry ?_ "_" table)
    (modify-syntax-entry ?/ ". 124b" table)
    (modify-syntax-entry ?* ". 23" table)
    (modify-syntax-entry ?\n "> b" table)
    (modify-syntax-entry ?\" "\"" table)
    (modify-syntax-entry ?\\ "\\" table)
    (dolist (char '(?! ?| ?@ ?+ ?- ?> ?= ?, ?\; ?:))
      (modify-syntax-entry char "." table))
    table)
  "Syntax table of `marie-mode': C-style comments, double-quoted strings.")

;;; Roles of names

(defun marie--in-code-p (&optional pos)
  "Whether POS (default point) is outside comments and strings."
  (not (nth 8 (save-excursion (syntax-ppss pos)))))

(defun marie--strip-comments (text)
  "TEXT without its comments, each replaced by a space."
  (replace-regexp-in-string "/\\*\\(?:.\\|\n\\)*?\\*/\\|//[^\n]*" " " text))

(defun marie--text-since (pos stops)
  "The code from the last match of STOPS before POS up to POS, trimmed.
STOPS is a regexp of single characters; matches in comments and strings
do not count."
  (save-excursion
    (goto-char pos)
    (let ((start (point-min)))
      (while (and (re-search-backward stops nil t)
                  (if (marie--in-code-p) (progn (setq start (1+ (point))) nil) t)))
      (string-trim (marie--strip-comments (buffer-substring-no-properties start pos))))))

(defun marie--statement-head (pos)
  "The code of the statement holding POS, from its start up to POS."
  (marie--text-since pos "[;{}]"))

(defun marie--next-code-char (pos)
  "The text right after POS, skipping blanks and comments: up to two characters."
  (save-excursion
    (goto-char pos)
    (forward-comment (buffer-size))
    (buffer-substring-no-properties (point) (min (point-max) (+ 2 (point))))))

(defun marie--opener-head (open)
  "The code before the bracket at OPEN, on the statement that it opens."
  (marie--statement-head open))

(defun marie--name-face (start end)
  "The face of the name between START and END, from where it stands."
  (let* ((name (buffer-substring-no-properties start end))
         (next (marie--next-code-char end))
         (head (marie--statement-head start))
         (open (nth 1 (save-excursion (syntax-ppss start))))
         (opener (and open (char-after open))))
    (cond
     ;; Inside parentheses: a parameter list or the arguments of a call.
     ((eq opener ?\()
      (let ((declaration (string-match-p "\\_<operation\\_>" (marie--opener-head open)))
            (item (marie--text-since start "[(,]")))
        (cond ((string-prefix-p ":" next) 'font-lock-variable-name-face)
              ((and declaration (string-suffix-p ":" item)) 'font-lock-type-face)
              (t 'font-lock-constant-face))))
     ;; Inside a flags / sensors / enum block.
     ((and (eq opener ?{)
           (string-match-p "\\`\\(?:flags\\|sensors\\)\\'" (marie--opener-head open)))
      'font-lock-variable-name-face)
     ((and (eq opener ?{) (string-match-p "\\`enum\\_>" (marie--opener-head open)))
      'font-lock-constant-face)
     ((string-prefix-p "(" next) 'font-lock-function-name-face)
     ((string-prefix-p "->" next) 'font-lock-function-name-face)
     ;; A unit's name, also after a statement that lacks its `;'.
     ((string-match-p "\\_<\\(?:mission\\|macro\\|world\\|enum\\)\\'" head) 'font-lock-type-face)
     ((string-match-p "\\`\\(?:and\\|or\\|action\\)\\'" head) 'marie-label-face)
     ((and (string-match-p "\\`\\(?:simple\\|elementary\\)\\'" head) (string-prefix-p ":" next))
      'marie-label-face)
     ((string-match-p "\\`\\(?:operation\\|on\\)\\'" head) 'font-lock-function-name-face)
     ((string-match-p "\\`\\(?:initial\\|during\\|final\\|turn_on\\|turn_off\\)\\s-*:" head)
      'font-lock-variable-name-face)
     ((string-match-p "\\`macros\\s-*:" head) 'font-lock-type-face)
     ((string-match-p "\\`replan\\s-*:" head)
      (and (equal name "off") 'font-lock-constant-face))
     ((string-match-p "\\`concurrency\\s-*:" head)
      (and (member name '("all" "any")) 'font-lock-constant-face))
     ((string-match-p "->" head)
      (and (member name '("ok" "fail")) 'font-lock-constant-face))
     ((and (string-match-p "\\`\\(?:init\\|at\\|on\\)\\_>.*:" head) (string-prefix-p "=" next))
      'font-lock-variable-name-face))))

(defvar marie--name-face nil
  "The face that `marie--search-name' chose for the name it found last.")

(defun marie--search-name (limit)
  "Find the next name before LIMIT that has a role, for font-lock."
  (let (found)
    (while (and (not found)
                (re-search-forward (concat "\\_<" marie--identifier "\\_>") limit t))
      (let ((start (match-beginning 0)) (end (match-end 0)))
        (when (and (marie--in-code-p start)
                   (not (member (match-string-no-properties 0) marie--reserved))
                   ;; Unit names after a number are the unit rule's.
                   (not (save-excursion
                          (goto-char start)
                          (looking-back "[0-9][ \t]*" (line-beginning-position)))))
          (let ((face (save-match-data (marie--name-face start end))))
            (when face
              (setq marie--name-face face found t)
              (set-match-data (list start end)))))))
    found))

(defconst marie-font-lock-keywords
  `((,(regexp-opt '("import") 'symbols) . font-lock-keyword-face)
    (,(regexp-opt (append marie--node-kinds marie--units) 'symbols) . font-lock-keyword-face)
    (,(regexp-opt marie--declarations 'symbols) . font-lock-keyword-face)
    (,(regexp-opt (append marie--clauses marie--world-keywords) 'symbols) . font-lock-builtin-face)
    (,(regexp-opt '("true" "false") 'symbols) . font-lock-constant-face)
    ;; `replan:' and `macros:' are clause keywords only before their `:'.
    ("\\(?:^\\|[{;]\\)[ \t]*\\_<\\(replan\\|macros\\)\\_>[ \t]*:" 1 font-lock-builtin-face)
    ("\\(?:^\\|[^A-Za-z0-9_.]\\)\\([0-9]+\\(?:\\.[0-9]+\\)?\\)\\(?:[ \t]*\\(m/s\\|min\\|ms\\|mm\\|cm\\|deg\\|rad\\|m\\|s\\)\\_>\\)?"
     (1 'marie-number-face)
     (2 'marie-unit-face nil t))
    ("!" . 'font-lock-negation-char-face)
    ("->\\|[|@+]" . 'marie-operator-face)
    (marie--search-name (0 marie--name-face)))
  "Highlighting of `marie-mode'.")

;;; Indentation

(defun marie--indentation ()
  "The column that the current line should start at."
  (save-excursion
    (back-to-indentation)
    (let ((ppss (syntax-ppss)))
      (if (and (nth 4 ppss) (not (eq (nth 7 ppss) 'b)) (nth 8 ppss)
               (save-excursion (goto-char (nth 8 ppss)) (looking-at-p "/\\*")))
          ;; Inside a block comment: line up with its text, or its `*'.
          (let ((star (looking-at-p "\\*")))
            (goto-char (nth 8 ppss))
            (+ (current-column) (if star 1 3)))
        (let ((closers (if (looking-at "[})]+") (- (match-end 0) (match-beginning 0)) 0)))
          (* marie-indent-offset (max 0 (- (car ppss) closers))))))))

(defun marie-indent-line ()
  "Indent the current line by its depth in braces and parentheses."
  (interactive)
  (let ((column (marie--indentation)))
    (if (<= (current-column) (current-indentation))
        (indent-line-to column)
      (save-excursion (indent-line-to column)))))

;;; Imenu

(defconst marie-imenu-generic-expression
  `(("Missions" ,(concat "^\\s-*mission\\s-+\\(" marie--identifier "\\)") 1)
    ("Macros" ,(concat "^\\s-*macro\\s-+\\(" marie--identifier "\\)") 1)
    ("Worlds" ,(concat "^\\s-*world\\s-+\\(" marie--identifier "\\)") 1)
    ("Operations" ,(concat "\\_<operation\\s-+\\(" marie--identifier "\\)") 1))
  "Imenu entries for the declarations; named nodes come from `marie--imenu-nodes'.")

(defconst marie--node-start
  (concat "\\_<\\(and\\|or\\|action\\|simple\\|elementary\\)\\_>"
          "\\(?:\\s-*\\(" marie--identifier "\\)\\)?\\(?:\\s-*\\(:\\)\\s-*\\("
          marie--identifier "\\)\\)?")
  "A node's keyword, its label or operation, and an operation after a label.")

(defun marie--node-at-point ()
  "The (NAME . LABELLED) of the node whose keyword matched `marie--node-start'.
The name is the label, else a leaf's operation, else a composite's kind."
  (let ((kind (match-string-no-properties 1))
        (first (match-string-no-properties 2))
        (after-colon (match-string-no-properties 4)))
    (cond ((member kind '("and" "or" "action"))
           (if first (cons first t) (cons kind nil)))
          (after-colon (cons first t))
          (t (cons (or first kind) nil)))))

(defun marie--children (open)
  "The children of the block opening at OPEN: (POSITION NAME LABELLED) each.
Names are numbered among siblings as node paths are: `name', `name#2', ..."
  (let ((depth (1+ (car (save-excursion (syntax-ppss open)))))
        (end (save-excursion (goto-char open) (ignore-errors (forward-sexp)) (point)))
        (seen (make-hash-table :test #'equal))
        children)
    (save-excursion
      (goto-char (1+ open))
      (while (re-search-forward marie--node-start end t)
        (let ((start (match-beginning 0)))
          (when (let ((ppss (save-excursion (syntax-ppss start))))
                  (and (not (nth 8 ppss)) (= (car ppss) depth)))
            (pcase-let* ((`(,name . ,labelled) (marie--node-at-point))
                         (count (1+ (gethash name seen 0))))
              (puthash name count seen)
              (push (list start (if (= count 1) name (format "%s#%d" name count)) labelled)
                    children)
              ;; Skip the node's own block: its nodes are not children here.
              (goto-char (match-end 0))
              (when (looking-at "[^;{]*{")
                (goto-char (1- (match-end 0)))
                (ignore-errors (forward-sexp))))))))
    (nreverse children)))

(defun marie--imenu-nodes ()
  "Imenu entries for the named nodes of every mission and macro, by node path."
  (let (entries)
    (cl-labels ((walk (open path)
                  (dolist (child (marie--children open))
                    (pcase-let ((`(,start ,name ,labelled) child))
                      (let ((child-path (concat path "/" name)))
                        (when labelled (push (cons child-path start) entries))
                        (save-excursion
                          (goto-char start)
                          (looking-at marie--node-start)
                          (goto-char (match-end 0))
                          (when (looking-at "\\(?:\\s-*([^)]*)\\)?[^;{]*\\({\\)")
                            (walk (match-beginning 1) child-path))))))))
      (save-excursion
        (goto-char (point-min))
        (while (re-search-forward (concat "\\_<\\(?:mission\\|macro\\)\\s-+\\("
                                          marie--identifier "\\)[^{;]*{")
                                  nil t)
          (when (marie--in-code-p (match-beginning 0))
            (let ((open (1- (match-end 0))) (root (match-string-no-properties 1)))
              (walk open root)
              (goto-char open)
              (ignore-errors (forward-sexp)))))))
    (nreverse entries)))

(defun marie-imenu-create-index ()
  "The imenu index: missions, macros, worlds, operations, and nodes by path."
  (let ((index (imenu--generic-function marie-imenu-generic-expression))
        (nodes (marie--imenu-nodes)))
    (if nodes (append index (list (cons "Nodes" nodes))) index)))

;;; marie check and marie fmt

(defconst marie-compilation-error-regexp
  '("^\\([^:\n]+\\):\\([0-9]+\\):\\([0-9]+\\): \\(?:error\\|\\(warning\\)\\|\\(note\\)\\): "
    1 2 3 (4 . 5))
  "Matches `file:line:col: error: message [code]' and its warnings and notes.")

(add-to-list 'compilation-error-regexp-alist-alist
             (cons 'marie marie-compilation-error-regexp))
(add-to-list 'compilation-error-regexp-alist 'marie)

(defun marie--check-command (file)
  "The shell command that checks FILE."
  (concat (shell-quote-argument marie-executable) " check " (shell-quote-argument file)))

(defun marie-check ()
  "Run `marie check' on the current file; the diagnostics go to *compilation*."
  (interactive)
  (unless buffer-file-name (user-error "The buffer has no file to check"))
  (when (buffer-modified-p) (save-buffer))
  (compile (marie--check-command buffer-file-name)))

(defun marie-format-buffer ()
  "Replace the buffer by what `marie fmt -' makes of it.
When the formatter finds an error the buffer stays as it is and the
diagnostics are shown in the *marie fmt* buffer, where `next-error' visits them."
  (interactive)
  (let ((output (generate-new-buffer " *marie fmt output*"))
        (errors-file (make-temp-file "marie-fmt-"))
        (source (current-buffer))
        (name (or buffer-file-name (buffer-name))))
    (unwind-protect
        (if (eq 0 (call-process-region (point-min) (point-max) marie-executable nil
                                       (list output errors-file) nil "fmt" "-"))
            (replace-buffer-contents output)
          (with-current-buffer (get-buffer-create "*marie fmt*")
            (let ((inhibit-read-only t))
              (erase-buffer)
              (insert-file-contents errors-file)
              ;; The formatter read standard input: the errors are this buffer's.
              (goto-char (point-min))
              (while (search-forward "<stdin>:" nil t)
                (replace-match (concat name ":") t t)))
            (compilation-mode)
            (setq-local compilation-error-regexp-alist '(marie))
            (display-buffer (current-buffer)))
          (with-current-buffer source
            (user-error "marie fmt: the buffer has errors, see *marie fmt*")))
      (kill-buffer output)
      (delete-file errors-file))))

(defvar marie-mode-map
  (let ((map (make-sparse-keymap)))
    (define-key map (kbd "C-c C-c") #'marie-check)
    (define-key map (kbd "C-c C-f") #'marie-format-buffer)
    map)
  "Keymap of `marie-mode'.")

;;;###autoload
(define-derived-mode marie-mode prog-mode "MARIE"
  "Major mode for MARIE plans, macro libraries and scripted worlds.

\\{marie-mode-map}"
  :syntax-table marie-mode-syntax-table
  (setq-local comment-start "// ")
  (setq-local comment-end "")
  (setq-local comment-start-skip "\\(?://+\\|/\\*+\\)\\s-*")
  (setq-local comment-multi-line t)
  (setq-local indent-tabs-mode nil)
  (setq-local indent-line-function #'marie-indent-line)
  (setq-local electric-indent-chars (append '(?{ ?} ?\( ?\)) electric-indent-chars))
  (setq-local font-lock-defaults '(marie-font-lock-keywords nil nil))
  (setq-local font-lock-multiline t)
  (setq-local imenu-generic-expression marie-imenu-generic-expression)
  (setq-local imenu-create-index-function #'marie-imenu-create-index)
  (setq-local imenu-case-fold-search nil)
  (when buffer-file-name
    (setq-local compile-command (marie--check-command buffer-file-name))))

;;;###autoload
(add-to-list 'auto-mode-alist '("\\.\\(?:plan\\|macro\\|world\\)\\'" . marie-mode))

(provide 'marie-mode)

;;; marie-mode.el ends here
