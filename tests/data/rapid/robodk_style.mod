%%%
  VERSION:1
  LANGUAGE:ENGLISH
%%%

MODULE MOD_PalletStation

! -------------------------------
! Generated off line for the pallet station, cell 4
! Robot: IRB 120, controller IRC5 compact
! -------------------------------

PERS tooldata tGripper := [TRUE,[[0.000000,0.000000,118.500000],[1.000000,0.000000,0.000000,0.000000]],[0.800,[0.000,0.000,45.000],[1.000000,0.000000,0.000000,0.000000],0.000,0.000,0.000]];
PERS wobjdata wPallet := [FALSE,TRUE,"",[[420.000000,-150.000000,12.500000],[1.000000,0.000000,0.000000,0.000000]],[[0.000000,0.000000,0.000000],[1.000000,0.000000,0.000000,0.000000]]];
VAR speeddata sApproach := [250,500,5000,1000];
VAR zonedata zMove := [FALSE,5,8,8,0.8,8,0.8];

PROC Main()
    ConfJ \Off;
    ConfL \Off;
    ! Program start: home
    MoveAbsJ [[0.000000,-0.000000,0.000000,-0.000000,90.000000,0.000000],[9E9,9E9,9E9,9E9,9E9,9E9]],sApproach,zMove,tGripper,\WObj:=wPallet;
    ! Approach pick
    MoveAbsJ [[-31.245871,18.334102,12.905566,-0.102030,58.760331,-31.140925],[9E9,9E9,9E9,9E9,9E9,9E9]],sApproach,zMove,tGripper,\WObj:=wPallet;
    MoveL [[35.000000,60.000000,40.000000],[0.000000,0.000000,1.000000,0.000000],[-1,0,-1,0],[9E9,9E9,9E9,9E9,9E9,9E9]],v100,fine,tGripper,\WObj:=wPallet;
    SetDO doGripClose, 1;
    WaitTime 0.350;
    MoveL [[35.000000,60.000000,120.000000],[0.000000,0.000000,1.000000,0.000000],[-1,0,-1,0],[9E9,9E9,9E9,9E9,9E9,9E9]],v250,z5,tGripper,\WObj:=wPallet;
    ! MoveAbsJ [[-31.245871,18.334102,12.905566,-0.102030,58.760331,-31.140925],[9E9,9E9,9E9,9E9,9E9,9E9]],sApproach,zMove,tGripper,\WObj:=wPallet;
    ! Transfer over the conveyor
    MoveAbsJ [[24.612004,5.218870,30.441902,14.007761,-55.392013,82.114600],[9E9,9E9,9E9,9E9,9E9,9E9]],sApproach,zMove,tGripper,\WObj:=wPallet;
    MoveAbsJ [[61.907300,31.009822,-4.877210,46.130000,-38.500127,121.450018],[9E9,9E9,9E9,9E9,9E9,9E9]],sApproach,fine,tGripper,\WObj:=wPallet;
    SetDO doGripClose, 0;
    WaitTime 0.200;
    TPWrite "Cycle done: MoveAbsJ home next";
    MoveAbsJ [[0.000000,-0.000000,0.000000,-0.000000,90.000000,0.000000],[9E9,9E9,9E9,9E9,9E9,9E9]],sApproach,zMove,tGripper,\WObj:=wPallet;
    ConfJ \On;
    ConfL \On;
ENDPROC
ENDMODULE
