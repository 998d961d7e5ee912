MODULE Crlf
  ! Bahnpunkte für Station 3 — geprüft
  CONST jointtarget jPlace := [[-45.5337,30.1893,10.0443,-2.6365,49.4404,135.0537],[9E9,9E9,9E9,9E9,9E9,9E9]];
  PROC main()
    MoveAbsJ jPlace, v200, fine, tool0;
    MoveAbsJ [[45.4709,30.2211,10.0218,2.3652,49.4454,-134.9443],[9E9,9E9,9E9,9E9,9E9,9E9]], v200, fine, tool0;
  ENDPROC
ENDMODULE