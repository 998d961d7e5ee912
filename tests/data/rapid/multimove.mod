MODULE 1_T_ROB1
  ! MultiMove, task T_ROB1: coordinated with T_ROB2 through \ID
  PERS tasks tlAll{2} := [["T_ROB1"],["T_ROB2"]];
  VAR syncident syncStart;
  VAR syncident syncMoveOn;
  VAR syncident syncMoveOff;
  VAR syncident syncEnd;
  CONST jointtarget jWait := [[-90,0,0,0,45,0],[9E9,9E9,9E9,9E9,9E9,9E9]];

  PROC main()
    MoveAbsJ jWait, v1000, z50, tool0;
    WaitSyncTask syncStart, tlAll;
    SyncMoveOn syncMoveOn, tlAll;
    MoveAbsJ [[-12.5,22.75,8.125,-31.5,41.25,64.0],[9E9,9E9,9E9,9E9,9E9,9E9]]\ID:=10, v200, z10, tool0;
    MoveAbsJ [[-10.25,24.5,6.875,-29.75,43.0,60.5],[9E9,9E9,9E9,9E9,9E9,9E9]]\ID:=20, v200, z10, tool0;
    MoveAbsJ [[-8.0,26.25,5.625,-28.0,44.75,57.0],[9E9,9E9,9E9,9E9,9E9,9E9]] \ID:=30, v200, fine, tool0;
    ! MoveAbsJ [[-8.0,26.25,5.625,-28.0,44.75,57.0],[9E9,9E9,9E9,9E9,9E9,9E9]] \ID:=40, v200, fine, tool0;
    SyncMoveOff syncMoveOff;
    MoveAbsJ jWait\NoEOffs, v1000, fine, tool0;
    WaitSyncTask syncEnd, tlAll;
  ENDPROC
ENDMODULE
